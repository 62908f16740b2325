//! Raw steps per second of HalfCheetah-v5 and Humanoid-v5 (one environment, one thread,
//! uniform random actions, auto-reset at episode end), as `make(id)` builds them.
//!
//! ```text
//! eval "$(scripts/setup_mujoco.sh --print-env)"
//! cargo run --release -p imitate-envs --features mujoco --example mujoco_bench [-- STEPS]
//! ```
use imitate_envs::{make, Action, Space};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::time::Instant;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let steps: usize = match std::env::args().nth(1) {
        Some(s) => s.parse()?,
        None => 100_000,
    };
    for id in ["HalfCheetah-v5", "Humanoid-v5"] {
        let mut env = make(id)?;
        let Space::Box { low, high } = env.action_space().clone() else {
            unreachable!("MuJoCo actions are boxes")
        };
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        // Actions drawn up front so that only the environment is timed.
        let actions: Vec<Vec<f32>> = (0..1024)
            .map(|_| {
                low.iter()
                    .zip(&high)
                    .map(|(&l, &h)| rng.random_range(l..=h))
                    .collect()
            })
            .collect();
        env.reset(Some(0));
        let mut episodes = 0;
        let start = Instant::now();
        for t in 0..steps {
            let s = env.step(Action::Continuous(&actions[t % actions.len()]))?;
            if s.terminated || s.truncated {
                env.reset(None);
                episodes += 1;
            }
        }
        let secs = start.elapsed().as_secs_f64();
        println!(
            "{id}: {steps} steps ({episodes} episodes) in {secs:.2} s = {:.0} steps/s",
            steps as f64 / secs
        );
    }
    Ok(())
}
