//! The learning check of `tests/mujoco_learning.rs` over several seeds: trains PPO (the `mujoco`
//! preset) or the test's small SAC on HalfCheetah-v5 and prints each seed's greedy return over 5
//! episodes, so the test's budgets can be checked against more than one seed.
//!
//! ```text
//! eval "$(scripts/setup_mujoco.sh --print-env)"
//! cargo run --release -p imitate-experiments --features mujoco --example mujoco_learning_seeds -- ppo 300000 0 1 2 3
//! ```

use imitate::rl::{PpoConfig, SacConfig};
use imitate_experiments::pipeline::{self, ExpertConfig, OutputMode};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let usage = "usage: mujoco_learning_seeds ppo|sac STEPS SEED...";
    let (Some(algo), Some(steps)) = (args.first(), args.get(1)) else {
        return Err(usage.into());
    };
    let steps: u64 = steps.parse().map_err(|e| format!("STEPS `{steps}`: {e}"))?;
    for s in &args[2..] {
        let seed: u64 = s.parse().map_err(|e| format!("SEED `{s}`: {e}"))?;
        let mut cfg = match algo.as_str() {
            "ppo" => ExpertConfig::ppo("HalfCheetah-v5", seed, steps, PpoConfig::mujoco()),
            "sac" => {
                // The test's SAC: smaller than the expert's, to fit CI.
                let sac = SacConfig {
                    learning_starts: 2_000,
                    hidden: vec![128, 128],
                    batch_size: 128,
                    ..SacConfig::default()
                };
                ExpertConfig::sac("HalfCheetah-v5", seed, steps, sac)
            }
            other => return Err(format!("`{other}`: {usage}").into()),
        };
        cfg.eval_episodes = 5;
        let tmp = tempfile::tempdir()?;
        let out = pipeline::train_expert(
            cfg,
            &tmp.path().join("run"),
            OutputMode::default(),
            &mut |_| {},
        )?;
        println!(
            "{algo} {steps} steps, seed {seed}: greedy return {:.1}",
            out.eval.mean_return
        );
    }
    Ok(())
}
