//! The `raw` item: CartPole-v1 stepped with random actions, without any learner.

use super::report;
use anyhow::Result;
use imitate_envs::{Action, VecActions, VecEnv};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::time::Instant;

/// Environment steps of each half of the `raw` item.
const RAW_STEPS: u64 = 5_000_000;

/// The `raw` item: one CartPole-v1, then a vector of 8, on one random stream.
pub(super) fn raw_cartpole(seed: u64) -> Result<()> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    single(&mut rng, seed, RAW_STEPS)?;
    vectorised(&mut rng, seed, RAW_STEPS)
}

/// `n` steps of one CartPole-v1, reset when an episode ends.
fn single(rng: &mut ChaCha8Rng, seed: u64, n: u64) -> Result<()> {
    let mut env = imitate_envs::make("CartPole-v1")?;
    env.reset(Some(seed));
    let t = Instant::now();
    for _ in 0..n {
        let s = env.step(Action::Discrete(rng.random_range(0..2)))?;
        if s.terminated || s.truncated {
            env.reset(None);
        }
    }
    report("raw CartPole-v1 (1 env)", n, t.elapsed().as_secs_f64(), "");
    Ok(())
}

/// `n` steps in all of a vector of 8 CartPole-v1 (which resets its own episodes).
fn vectorised(rng: &mut ChaCha8Rng, seed: u64, n: u64) -> Result<()> {
    let mut venv = VecEnv::new(8, || imitate_envs::make("CartPole-v1"))?;
    venv.reset(seed);
    let mut actions = vec![0usize; 8];
    let t = Instant::now();
    for _ in 0..n / 8 {
        actions.iter_mut().for_each(|x| *x = rng.random_range(0..2));
        venv.step(VecActions::Discrete(&actions))?;
    }
    report(
        "raw CartPole-v1 (VecEnv x8)",
        n,
        t.elapsed().as_secs_f64(),
        "",
    );
    Ok(())
}
