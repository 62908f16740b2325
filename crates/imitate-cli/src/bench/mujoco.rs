//! The MuJoCo items (they need the `mujoco` feature): `mujoco` (HalfCheetah-v5 and Humanoid-v5
//! raw stepping, PPO, GAIL, GAIL-norm and SAC training) and `sac` (SAC alone, then DAC and
//! SQIL on the same schedule).

use super::{adversarial, report, time_until};
use anyhow::Result;
use imitate::imitation::dac::{Dac, DacConfig};
use imitate::imitation::gail::Gail;
use imitate::imitation::sqil::{Sqil, SqilConfig};
use imitate::imitation::{Demonstrations, Method};
use imitate::rl::{Ppo, PpoConfig, Sac, SacConfig};
use imitate::trainer::Trainer;
use imitate_envs::Action;
use imitate_experiments::pipeline::{self, ExpertConfig, OutputMode};
use rand::{Rng, SeedableRng};
use std::time::Instant;

/// The environments of the `mujoco` item, with their raw and training step counts.
const ENVS: [(&str, u64, u64); 2] = [
    ("HalfCheetah-v5", 200_000, 50_000),
    ("Humanoid-v5", 50_000, 20_000),
];

/// The `mujoco` item. GAIL learns from 20 demonstrations of a short PPO run (throughput does
/// not depend on their quality), with the learner settings `imitate reproduce` uses.
pub(super) fn run(seed: u64) -> Result<()> {
    for (id, raw_steps, steps) in ENVS {
        let raw_rate = raw(id, raw_steps, seed)?;
        let mut ppo = Ppo::new(id, PpoConfig::mujoco(), seed, steps)?;
        let (n, secs) = time_until(&mut ppo, steps)?;
        report(&format!("PPO {id} (mujoco)"), n, secs, "");
        let tmp = tempfile::tempdir()?;
        let demos = short_run_demos(id, seed, tmp.path())?;
        for method in [Method::Gail, Method::GailNorm] {
            gail(id, method, &demos, seed, steps, raw_rate)?;
        }
        let sac_steps = if id == "Humanoid-v5" { 1_000 } else { 3_000 };
        sac(id, sac_steps, seed)?;
    }
    Ok(())
}

/// The `sac` item: 1000 gradient steps on HalfCheetah-v5, then on Humanoid-v5, each of SAC,
/// DAC and SQIL.
pub(super) fn sac_item(seed: u64) -> Result<()> {
    for id in ["HalfCheetah-v5", "Humanoid-v5"] {
        let sac_rate = sac(id, 1_000, seed)?;
        off_policy(id, 1_000, seed, sac_rate)?;
    }
    Ok(())
}

/// DAC (its default discriminator, updated every step) and SQIL on SAC's schedule of
/// [`sac`], from 5 demonstrations of the committed expert `experts/ID` (run from the
/// repository's root), each printed with its rate as a fraction of SAC's `sac_rate`.
fn off_policy(id: &str, steps: u64, seed: u64, sac_rate: f64) -> Result<()> {
    let expert = std::path::Path::new("experts").join(id);
    if !expert.join("policy.json").exists() {
        println!(
            "DAC/SQIL {id}: skipped ({} not found; run from the repository's root)",
            expert.display()
        );
        return Ok(());
    }
    let tmp = tempfile::tempdir()?;
    let demos = pipeline::record_demos(&expert, 5, seed, false, &tmp.path().join("d.npz"), true)?;
    let sac = SacConfig {
        learning_starts: 1_000,
        steps_per_iteration: 1_000,
        ..SacConfig::default()
    };
    let dac = DacConfig {
        sac: sac.clone(),
        ..DacConfig::default()
    };
    let sqil = SqilConfig {
        sac,
        ..SqilConfig::default()
    };
    let mut learners: [(&str, Box<dyn Trainer>); 2] = [
        ("DAC", Box::new(Dac::new(id, &demos, dac, seed)?)),
        ("SQIL", Box::new(Sqil::new(id, &demos, sqil, seed)?)),
    ];
    for (name, learner) in &mut learners {
        learner.iterate()?;
        let (n, secs) = time_until(learner.as_mut(), steps)?;
        let note = format!("{:.2} x SAC's rate", n as f64 / secs / sac_rate);
        report(&format!("{name} {id} (default)"), n, secs, &note);
    }
    Ok(())
}

/// `n` steps of `id` with uniform actions in [-0.4, 0.4]; returns the steps per second.
fn raw(id: &str, n: u64, seed: u64) -> Result<f64> {
    let mut env = imitate_envs::make(id)?;
    let dim = env.action_space().flat_dim();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    env.reset(Some(seed));
    let mut act = vec![0.0f32; dim];
    let t = Instant::now();
    for _ in 0..n {
        act.iter_mut()
            .for_each(|x| *x = rng.random_range(-0.4..=0.4f32));
        let s = env.step(Action::Continuous(&act))?;
        if s.terminated || s.truncated {
            env.reset(None);
        }
    }
    let secs = t.elapsed().as_secs_f64();
    report(&format!("raw {id} (1 env)"), n, secs, "random actions");
    Ok(n as f64 / secs)
}

/// Trains a PPO expert on `id` for 4096 steps in `dir` and records 20 demonstrations from it.
fn short_run_demos(id: &str, seed: u64, dir: &std::path::Path) -> Result<Demonstrations> {
    let mut cfg = ExpertConfig::ppo(id, seed, 4096, PpoConfig::mujoco());
    cfg.eval_episodes = 1;
    pipeline::train_expert(cfg, &dir.join("policy"), OutputMode::default(), &mut |_| {})?;
    let demos_path = dir.join("demos.npz");
    pipeline::record_demos(&dir.join("policy"), 20, seed, false, &demos_path, true)?;
    Ok(pipeline::load_demos_for(&demos_path, id)?)
}

/// `steps` environment steps of the adversarial `method` (mujoco PPO learner) on `id`, printed
/// with its throughput as a fraction of `raw_rate`.
fn gail(
    id: &str,
    method: Method,
    demos: &Demonstrations,
    seed: u64,
    steps: u64,
    raw_rate: f64,
) -> Result<()> {
    let (name, cfg) = (method.name(), adversarial(method, PpoConfig::mujoco())?);
    let mut gail = Gail::new(id, demos, cfg, seed, steps)?;
    let (n, secs) = time_until(&mut gail, steps)?;
    report(
        &format!("{name} {id} (mujoco)"),
        n,
        secs,
        &format!("{:.2} x raw stepping", n as f64 / secs / raw_rate),
    );
    Ok(())
}

/// SAC's gradient-step phase (after 1000 random steps), CleanRL's 256x256 networks, with its
/// arithmetic rate against the matrix-product peak measured just before, on the engine's
/// threads ([`imitate::nn::engine::threads`]); returns its env steps per second.
pub(super) fn sac(id: &str, steps: u64, seed: u64) -> Result<f64> {
    let cfg = SacConfig {
        learning_starts: 1_000,
        steps_per_iteration: 1_000,
        ..SacConfig::default()
    };
    let threads = imitate::nn::engine::threads();
    let peak = super::kernels::peak_gflops(threads)?;
    let mut sac = Sac::new(id, cfg, seed)?;
    sac.iterate()?;
    let (n, secs) = time_until(&mut sac, steps)?;
    let gflop = 2.0 * sac.fmas_per_gradient_step() as f64 / 1e9;
    let rate = gflop * n as f64 / secs;
    report(
        &format!("SAC {id} (default)"),
        n,
        secs,
        &format!(
            "one gradient step per env step, batch 256; {gflop:.3} GFLOP per step, {rate:.1} \
             GFLOP/s = {:.0}% of the {peak:.1} GFLOP/s product peak; {threads} engine thread(s)",
            100.0 * rate / peak
        ),
    );
    Ok(n as f64 / secs)
}
