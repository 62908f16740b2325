//! DAC and SQIL learn HalfCheetah-v5 within a CI budget: from 50 demonstrations of the committed
//! SAC expert, 30k environment steps with SAC's networks at 128 units and minibatches of 128
//! (as the SAC learning test, `mujoco_learning.rs`), each ends clearly above a random policy.
//! "Clearly" is that test's margin, fixed in advance: 500 return above random (about -280).
//! Neither learner ever sees the environment's reward.
//!
//! Measured on an AMD EPYC with the reproducible kernels before the test was written (the
//! same settings by the command line: `imitate train --algo dac|sqil --env HalfCheetah-v5
//! --demos results/demos/HalfCheetah-v5.npz --steps 30000 --learning-starts 2000 --sac-hidden
//! 128,128 --sac-batch 128 --eval-episodes 3 --seed K`), greedy returns at seeds 0, 1, 2: DAC
//! 417, 3235, 947; SQIL 765, 391, 487; random about -280, so every seed clears the margin and
//! the test runs seed 0 of each (DAC 150 s, SQIL 70-115 s beside other work).
#![cfg(feature = "mujoco")]

use imitate::imitation::Method;
use imitate_experiments::pipeline::{self, OutputMode, TrainConfig};
use std::path::Path;

const ENV: &str = "HalfCheetah-v5";
const MARGIN: f64 = 500.0;

/// `method` at seed 0 on the demonstrations in `demos`; returns its greedy mean return.
fn run(method: Method, demos: &Path, out: &Path) -> f64 {
    let mut cfg = TrainConfig::for_method(method, ENV, demos.into(), 0, 30_000, Default::default());
    let sac = match (cfg.dac.as_mut(), cfg.sqil.as_mut()) {
        (Some(d), _) => &mut d.sac,
        (_, Some(q)) => &mut q.sac,
        _ => unreachable!("an off-policy method"),
    };
    sac.learning_starts = 2_000;
    sac.hidden = vec![128, 128];
    sac.batch_size = 128;
    cfg.eval_episodes = 3;
    cfg.checkpoint_every = 0;
    let o = pipeline::train_imitation(cfg, out, OutputMode::default(), &mut |_| {}).expect("run");
    eprintln!(
        "{method}: greedy {:.1} +- {:.1} over {} episodes after {} steps",
        o.eval.mean_return, o.eval.std_return, o.eval.episodes, o.env_steps
    );
    o.eval.mean_return
}

#[test]
fn dac_and_sqil_learn_half_cheetah_from_demonstrations_within_30k_steps() {
    let tmp = tempfile::tempdir().expect("tmp");
    let expert = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../experts")
        .join(ENV);
    let demos = tmp.path().join("demos.npz");
    pipeline::record_demos(&expert, 50, 0, false, &demos, false).expect("demos");
    let random = imitate::eval::random_baseline(ENV, 5, 1, &tmp.path().join("cache"))
        .expect("random")
        .mean_return;
    let returns: Vec<(Method, f64)> = std::thread::scope(|s| {
        let handles: Vec<_> = [Method::Dac, Method::Sqil]
            .into_iter()
            .map(|m| {
                let (d, out) = (&demos, tmp.path().join(m.name()));
                s.spawn(move || (m, run(m, d, &out)))
            })
            .collect();
        handles
            .into_iter()
            .map(|h| h.join().expect("a run panicked"))
            .collect()
    });
    for (m, r) in returns {
        assert!(
            r > random + MARGIN,
            "{m}: {r:.1} against random {random:.1}"
        );
    }
}
