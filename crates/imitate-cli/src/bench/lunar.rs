//! The `lunar` item: LunarLander-v3 raw stepping (discrete and continuous), then PPO, GAIL and
//! GAIL-norm training throughput.

use super::{adversarial, report};
use anyhow::{Context, Result};
use imitate::imitation::gail::Gail;
use imitate::imitation::{Demonstrations, Method};
use imitate::rl::{Ppo, PpoConfig};
use imitate::trainer::Trainer;
use imitate_envs::{Action, Space};
use imitate_experiments::pipeline;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::path::Path;
use std::time::Instant;

/// Raw environment steps of each LunarLander variant.
const RAW_STEPS: u64 = 300_000;
/// Environment steps of each training run.
const TRAIN_STEPS: u64 = 200_000;

/// The `lunar` item; GAIL learns from 50 demonstrations of `expert`.
pub(super) fn run(expert: &Path, seed: u64) -> Result<()> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    for id in ["LunarLander-v3", "LunarLanderContinuous-v3"] {
        raw(id, &mut rng, seed, RAW_STEPS)?;
    }
    ppo(seed, TRAIN_STEPS)?;
    let tmp = tempfile::tempdir()?;
    let demos_path = tmp.path().join("lunar.npz");
    pipeline::record_demos(expert, 50, seed, false, &demos_path, true)
        .with_context(|| format!("recording demonstrations from {}", expert.display()))?;
    let demos = pipeline::load_demos_for(&demos_path, "LunarLander-v3")?;
    for method in [Method::Gail, Method::GailNorm] {
        gail(method, &demos, seed, TRAIN_STEPS)?;
    }
    Ok(())
}

/// `n` steps of `id` with uniformly random actions (of either action space).
fn raw(id: &str, rng: &mut ChaCha8Rng, seed: u64, n: u64) -> Result<()> {
    let mut env = imitate_envs::make(id)?;
    env.reset(Some(seed));
    let t = Instant::now();
    for _ in 0..n {
        // The continuous action is drawn whatever the space: the stream of actions depends on it.
        let a2 = [
            rng.random_range(-1.0..=1.0f32),
            rng.random_range(-1.0..=1.0f32),
        ];
        let action = match env.action_space() {
            Space::Discrete { n } => Action::Discrete(rng.random_range(0..*n)),
            Space::Box { .. } => Action::Continuous(&a2),
        };
        let s = env.step(action)?;
        if s.terminated || s.truncated {
            env.reset(None);
        }
    }
    report(
        &format!("raw {id} (1 env)"),
        n,
        t.elapsed().as_secs_f64(),
        "random actions",
    );
    Ok(())
}

/// `steps` environment steps of PPO (lunar preset) on LunarLander-v3.
fn ppo(seed: u64, steps: u64) -> Result<()> {
    let mut ppo = Ppo::new("LunarLander-v3", PpoConfig::lunar(), seed, steps)?;
    let t = Instant::now();
    while ppo.env_steps() < steps {
        Trainer::iterate(&mut ppo)?;
    }
    report(
        "PPO LunarLander-v3 (lunar)",
        ppo.env_steps(),
        t.elapsed().as_secs_f64(),
        "",
    );
    Ok(())
}

/// `steps` environment steps of the adversarial `method` (lunar PPO learner) on LunarLander-v3.
fn gail(method: Method, demos: &Demonstrations, seed: u64, steps: u64) -> Result<()> {
    let (name, cfg) = (method.name(), adversarial(method, PpoConfig::lunar())?);
    let mut gail = Gail::new("LunarLander-v3", demos, cfg, seed, steps)?;
    let t = Instant::now();
    while gail.env_steps() < steps {
        gail.iterate()?;
    }
    report(
        &format!("{name} LunarLander-v3 (lunar)"),
        gail.env_steps(),
        t.elapsed().as_secs_f64(),
        "",
    );
    Ok(())
}
