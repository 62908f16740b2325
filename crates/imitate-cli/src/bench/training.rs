//! The CartPole-v1 training items: PPO and GAIL throughput (`ppo`, `gail`), GAIL's wall time to
//! 0.95 normalised (`gail-to-score`), BC (`bc`), and the expert demonstrations they learn from.

use super::report;
use anyhow::Result;
use imitate::eval;
use imitate::imitation::gail::{Gail, GailConfig};
use imitate::rl::{Ppo, PpoConfig};
use imitate::trainer::Trainer;
use imitate_experiments::pipeline::{self, ExpertConfig, OutputMode};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Environment steps within which `gail-to-score` must reach 0.95 normalised.
pub(super) const TO_SCORE_BUDGET: u64 = 200_000;

/// The `ppo` item: `steps` environment steps of PPO (default preset) on CartPole-v1.
pub(super) fn ppo(steps: u64, seed: u64) -> Result<()> {
    let mut ppo = Ppo::new("CartPole-v1", PpoConfig::default(), seed, steps)?;
    let t = Instant::now();
    while ppo.env_steps() < steps {
        Trainer::iterate(&mut ppo)?;
    }
    let ret = ppo.recent_return().unwrap_or(f64::NAN);
    report(
        "PPO CartPole-v1 (default)",
        ppo.env_steps(),
        t.elapsed().as_secs_f64(),
        &format!("final training return {ret:.1}"),
    );
    Ok(())
}

/// The `gail` item: `steps` environment steps of GAIL (default configuration) on CartPole-v1
/// from the demonstrations in `demos`.
pub(super) fn gail(demos: &Path, steps: u64, seed: u64) -> Result<()> {
    let demos = pipeline::load_demos_for(demos, "CartPole-v1")?;
    let mut gail = Gail::new("CartPole-v1", &demos, GailConfig::default(), seed, steps)?;
    let t = Instant::now();
    while gail.env_steps() < steps {
        gail.iterate()?;
    }
    let ret = gail.generator.recent_return().unwrap_or(f64::NAN);
    report(
        "GAIL CartPole-v1 (default)",
        gail.env_steps(),
        t.elapsed().as_secs_f64(),
        &format!("final training return {ret:.1}"),
    );
    Ok(())
}

/// The `bc` item: behaviour cloning (default configuration, early stopping) on the
/// demonstrations in `demos`; the rate is demonstration rows fitted per second (training rows
/// times epochs, validation included in the time).
pub(super) fn bc(demos: &Path, seed: u64) -> Result<()> {
    use imitate::imitation::bc::{train_bc, BcConfig};
    let demos = pipeline::load_demos_for(demos, "CartPole-v1")?;
    let config = BcConfig::default();
    let t = Instant::now();
    let guard = imitate::divergence::DivergenceGuard::DEFAULT;
    let (_, rep) = train_bc(&demos, &config, &guard, seed, &mut |_| Ok(()))?;
    let secs = t.elapsed().as_secs_f64();
    let rows = demos.len() as f64 * (1.0 - config.val_fraction);
    println!(
        "{:<32} {:>10.0} rows/s       {:>3} epochs  {secs:>7.2} s  peak {:>6.1} MiB  best epoch {}, validation loss {:.4}",
        "BC CartPole-v1 (default)",
        rows * rep.epochs as f64 / secs,
        rep.epochs,
        super::peak_mib().unwrap_or(f64::NAN),
        rep.best_epoch,
        rep.best_val_loss
    );
    Ok(())
}

/// How a `gail-to-score` run went: where it reached 0.95 (steps, score), if it did, and the
/// seconds spent training and in the evaluation checks.
struct ToScore {
    reached: Option<(u64, f64)>,
    train_secs: f64,
    eval_secs: f64,
}

/// The `gail-to-score` item: GAIL on CartPole-v1 until 10 greedy episodes score 0.95
/// normalised, timing the training apart from the checks.
pub(super) fn gail_to_score(demos: &Path, seed: u64) -> Result<()> {
    let demos = pipeline::load_demos_for(demos, "CartPole-v1")?;
    // The reports' zero, as every normalized score in the project.
    let episodes = pipeline::evaluate::RANDOM_EPISODES.min as usize;
    let random = pipeline::evaluate::random_zero("CartPole-v1", episodes, &eval::cache_dir())?;
    let random = random.mean_return;
    let expert = demos.meta.expert_return;
    let budget = TO_SCORE_BUDGET;
    let mut gail = Gail::new("CartPole-v1", &demos, GailConfig::default(), seed, budget)?;
    let run = train_to_score(&mut gail, budget, expert, random)?;
    let (train_secs, eval_secs) = (run.train_secs, run.eval_secs);
    match run.reached {
        Some((steps, score)) => report(
            "GAIL CartPole-v1 to 0.95 normalised",
            steps,
            train_secs,
            &format!(
                "score {score:.3} (10 greedy episodes); training {train_secs:.2} s + evaluation checks {eval_secs:.2} s"
            ),
        ),
        None => println!("GAIL CartPole-v1 did not reach 0.95 normalised within {budget} steps"),
    }
    Ok(())
}

/// Iterates `gail` until it scores 0.95 normalised (between `random` and `expert`) or has taken
/// `budget` environment steps.
fn train_to_score(gail: &mut Gail, budget: u64, expert: f64, random: f64) -> Result<ToScore> {
    let mut run = ToScore {
        reached: None,
        train_secs: 0.0,
        eval_secs: 0.0,
    };
    while gail.env_steps() < budget {
        let t = Instant::now();
        gail.iterate()?;
        run.train_secs += t.elapsed().as_secs_f64();
        // Check every 10 iterations (2560 steps) with 10 greedy episodes.
        if gail.generator.iteration().is_multiple_of(10) {
            let t = Instant::now();
            let s = eval::evaluate(gail.generator.actor(), "CartPole-v1", 10, 1, true)?;
            run.eval_secs += t.elapsed().as_secs_f64();
            let score = eval::normalized_score(s.mean_return, expert, random);
            if score >= 0.95 {
                run.reached = Some((gail.env_steps(), score));
                break;
            }
        }
    }
    Ok(run)
}

/// Trains a CartPole expert and records 50 demonstrations in `dir`.
pub(super) fn make_demos(dir: &Path, seed: u64) -> Result<PathBuf> {
    let expert = dir.join("bench-expert");
    let demos = dir.join("bench-demos.npz");
    if demos.exists() {
        return Ok(demos);
    }
    let cfg = ExpertConfig {
        eval_episodes: 20,
        checkpoint_every: 0,
        ..ExpertConfig::ppo("CartPole-v1", seed, 150_000, PpoConfig::default())
    };
    let out = pipeline::train_expert(
        cfg,
        &expert,
        OutputMode {
            force: true,
            resume: false,
        },
        &mut |_| {},
    )?;
    println!(
        "(expert for the benchmark: {:.1} over {} episodes)",
        out.eval.mean_return, out.eval.episodes
    );
    pipeline::record_demos(&expert, 50, seed, false, &demos, true)?;
    Ok(demos)
}
