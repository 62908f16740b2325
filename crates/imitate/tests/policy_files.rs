//! The policy files (`policy.json` + `policy.safetensors`): thousands of seeded mutations of the
//! committed experts' files give an error naming a file, or a policy that acts, never a panic
//! or an allocation abort.

use imitate::policy::{Actor, POLICY_META, POLICY_WEIGHTS};
use rand::SeedableRng;
use std::path::{Path, PathBuf};

mod mutate;

fn expert(env: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../experts")
        .join(env)
}

/// Loads the policy in `dir` and, if it loads, acts once greedily; fails the test (naming the
/// mutation) on a panic. Returns whether it loaded.
fn loads_without_panic(dir: &Path, case: usize) -> bool {
    let run = || -> imitate::Result<()> {
        let (actor, _) = Actor::load(dir)?;
        actor.act(&vec![0.0; actor.spec.obs_dim], None)?;
        Ok(())
    };
    match std::panic::catch_unwind(run) {
        Ok(result) => result.is_ok(),
        Err(_) => panic!("mutation {case}: loading or acting panicked (files kept in {dir:?})"),
    }
}

/// A categorical (CartPole), a Gaussian (LunarLanderContinuous) and a squashed SAC
/// (HalfCheetah) policy, each mutated in its weights file, in its JSON's text and in its JSON's
/// values.
#[test]
fn mutated_policies_never_panic_the_loader() {
    let tmp = tempfile::tempdir().expect("tmp");
    let dir = tmp.path();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(18);
    let (mut loaded, mut refused) = ([0usize; 3], [0usize; 3]);
    for env in ["CartPole-v1", "LunarLanderContinuous-v3", "HalfCheetah-v5"] {
        let weights = std::fs::read(expert(env).join(POLICY_WEIGHTS)).expect("weights");
        let meta_text = std::fs::read(expert(env).join(POLICY_META)).expect("policy.json");
        let meta: serde_json::Value = serde_json::from_slice(&meta_text).expect("json");
        std::fs::write(dir.join(POLICY_WEIGHTS), &weights).expect("write");
        std::fs::write(dir.join(POLICY_META), &meta_text).expect("write");
        assert!(loads_without_panic(dir, 0), "{env}: the good files load");
        for case in 0..1200 {
            let kind = case % 3;
            let (w, m) = match kind {
                0 => (mutate::bytes(&mut rng, &weights), meta_text.clone()),
                1 => (weights.clone(), mutate::bytes(&mut rng, &meta_text)),
                _ => {
                    let v = mutate::json_value(&mut rng, &meta);
                    (weights.clone(), serde_json::to_vec(&v).expect("json"))
                }
            };
            std::fs::write(dir.join(POLICY_WEIGHTS), &w).expect("write");
            std::fs::write(dir.join(POLICY_META), &m).expect("write");
            if loads_without_panic(dir, case) {
                loaded[kind] += 1;
            } else {
                refused[kind] += 1;
            }
        }
    }
    eprintln!("loaded {loaded:?}, refused {refused:?} (weights, JSON text, JSON values)");
    assert!(refused.iter().all(|&n| n > 100), "{refused:?}");
    assert!(loaded[0] > 0, "flipped weight bits still load: {loaded:?}");
}
