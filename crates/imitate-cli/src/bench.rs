//! `imitate bench`: throughput figures, printed (never asserted). Each item runs in its own
//! child process so that its peak memory is its own.

use anyhow::{bail, Context, Result};
use clap::ValueEnum;
use imitate::eval;
use imitate::imitation::gail::{Gail, GailConfig};
use imitate::imitation::Method;
use imitate::rl::{Ppo, PpoConfig};
use imitate::trainer::Trainer;
use imitate_envs::{Action, VecActions, VecEnv};
use imitate_experiments::pipeline::{self, ExpertConfig, OutputMode};
use rand::{Rng, SeedableRng};
use std::path::PathBuf;
use std::time::Instant;

/// What to measure.
#[derive(Clone, Copy, PartialEq, Eq, ValueEnum, Debug)]
pub enum Item {
    /// Raw CartPole-v1 stepping with random actions (one env, then a vector of 8).
    Raw,
    /// PPO training on CartPole-v1 (default preset).
    Ppo,
    /// GAIL training on CartPole-v1 from 50 expert demonstrations.
    Gail,
    /// Wall time for GAIL to reach 0.95 normalised from 50 demonstrations.
    GailToScore,
    /// Residual-normalization statistics (paper mode) of 10^6 states x 400 features.
    NormStats,
    /// SAC training alone: 1000 gradient steps on HalfCheetah-v5 and on Humanoid-v5 (needs the
    /// `mujoco` feature).
    Sac,
    /// One Adam step over SAC's Humanoid-v5 twin Q-networks (2 x 365-256-256-1), with every
    /// unit alive and with half the first layer's units dead.
    Adam,
    /// Matrix products of the networks' shapes (forward and both backward products of a
    /// layer) on the native and the reproducible kernel paths, in GFLOP/s.
    Kernels,
    /// LunarLander-v3: raw stepping (discrete and continuous), PPO and GAIL training.
    Lunar,
    /// HalfCheetah-v5 and Humanoid-v5 (needs the `mujoco` feature): raw stepping, PPO, GAIL,
    /// GAIL-norm and SAC training, and GAIL's throughput as a fraction of raw stepping.
    Mujoco,
}

/// Options of `imitate bench`.
#[derive(clap::Args)]
pub struct BenchArgs {
    /// Measure only this item (default: all, each in a child process).
    #[arg(long, value_enum)]
    item: Option<Item>,
    /// Environment steps for the PPO and GAIL throughput items.
    #[arg(long, default_value_t = 200_000)]
    steps: u64,
    /// Demonstrations to use (default: train a CartPole expert and record 50 episodes).
    #[arg(long)]
    demos: Option<PathBuf>,
    /// Seed.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Scratch directory for the expert and demonstrations (default: a temporary directory).
    #[arg(long)]
    work_dir: Option<PathBuf>,
    /// The LunarLander-v3 expert whose demonstrations GAIL learns from in the `lunar` item.
    #[arg(long, default_value = "experts/LunarLander-v3")]
    lunar_expert: PathBuf,
}

/// Peak resident memory of this process (VmHWM), in MiB.
fn peak_mib() -> Option<f64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb / 1024.0)
}

fn report(name: &str, steps: u64, secs: f64, extra: &str) {
    println!(
        "{name:<32} {:>10.0} env steps/s  {steps:>9} steps  {secs:>7.2} s  peak {:>6.1} MiB  {extra}",
        steps as f64 / secs,
        peak_mib().unwrap_or(f64::NAN)
    );
}

/// Runs the benchmarks.
pub fn run(a: BenchArgs) -> Result<()> {
    let Some(item) = a.item else {
        let exe = std::env::current_exe().context("locating the imitate binary")?;
        let tmp = tempfile::tempdir().context("creating a scratch directory")?;
        let work = a
            .work_dir
            .clone()
            .unwrap_or_else(|| tmp.path().to_path_buf());
        let kernels = imitate::nn::kernel_path()?;
        println!(
            "imitate {} bench; RAYON_NUM_THREADS={}; {}",
            imitate::VERSION,
            std::env::var("RAYON_NUM_THREADS").unwrap_or_default(),
            imitate::nn::ComputeInfo::current()?.summary()
        );
        let demos = match &a.demos {
            Some(d) => d.clone(),
            None => make_demos(&work, a.seed)?,
        };
        for item in [
            Item::Raw,
            Item::Ppo,
            Item::Gail,
            Item::GailToScore,
            Item::NormStats,
            Item::Adam,
            Item::Kernels,
        ] {
            let name = item
                .to_possible_value()
                .map(|v| v.get_name().to_string())
                .unwrap_or_default();
            let status = std::process::Command::new(&exe)
                .args(["--kernels", kernels.name()])
                .args(["bench", "--item", &name, "--steps", &a.steps.to_string()])
                .args(["--seed", &a.seed.to_string(), "--demos"])
                .arg(&demos)
                .arg("--lunar-expert")
                .arg(&a.lunar_expert)
                .status()
                .context("running a bench item")?;
            if !status.success() {
                bail!("bench item {name} failed");
            }
        }
        return Ok(());
    };
    let demos_path = || -> Result<PathBuf> {
        a.demos
            .clone()
            .context("--demos is required with --item gail/gail-to-score")
    };
    match item {
        Item::Mujoco => mujoco(a.seed)?,
        Item::Sac => {
            for id in ["HalfCheetah-v5", "Humanoid-v5"] {
                sac(id, 1_000, a.seed)?;
            }
        }
        Item::Lunar => {
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(a.seed);
            for id in ["LunarLander-v3", "LunarLanderContinuous-v3"] {
                let mut env = imitate_envs::make(id)?;
                env.reset(Some(a.seed));
                let n = 300_000u64;
                let t = Instant::now();
                for _ in 0..n {
                    let a2 = [
                        rng.random_range(-1.0..=1.0f32),
                        rng.random_range(-1.0..=1.0f32),
                    ];
                    let action = match env.action_space() {
                        imitate_envs::Space::Discrete { n } => {
                            Action::Discrete(rng.random_range(0..*n))
                        }
                        imitate_envs::Space::Box { .. } => Action::Continuous(&a2),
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
            }
            let steps = 200_000;
            let mut ppo = Ppo::new("LunarLander-v3", PpoConfig::lunar(), a.seed, steps)?;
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
            let tmp = tempfile::tempdir()?;
            let demos_path = tmp.path().join("lunar.npz");
            pipeline::record_demos(&a.lunar_expert, 50, a.seed, false, &demos_path, true)
                .with_context(|| {
                    format!("recording demonstrations from {}", a.lunar_expert.display())
                })?;
            let demos = pipeline::load_demos_for(&demos_path, "LunarLander-v3")?;
            for method in [Method::Gail, Method::GailNorm] {
                let (name, cfg) = (method.name(), adversarial(method, PpoConfig::lunar())?);
                let mut gail = Gail::new("LunarLander-v3", &demos, cfg, a.seed, steps)?;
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
            }
        }
        Item::NormStats => {
            use imitate::imitation::residual_state_norm::{compute_stats, StateNormConfig};
            let (n, d) = (1_000_000usize, 400usize);
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(a.seed);
            let states: Vec<f32> = (0..n * d).map(|_| rng.random_range(-3.0..3.0f32)).collect();
            let t = Instant::now();
            let s = compute_stats(&states, d, &StateNormConfig::paper())?;
            let secs = t.elapsed().as_secs_f64();
            println!(
                "{:<32} {:>10.0} states/s  {n} x {d}  {secs:>7.2} s  peak {:>6.1} MiB  (median, IQR, mid-range per feature; guarded {})",
                "normalization statistics",
                n as f64 / secs,
                peak_mib().unwrap_or(f64::NAN),
                s.guarded_midrange
            );
        }
        Item::Adam => adam(a.seed)?,
        Item::Kernels => kernels(a.seed)?,
        Item::Raw => {
            let mut env = imitate_envs::make("CartPole-v1")?;
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(a.seed);
            env.reset(Some(a.seed));
            let n = 5_000_000u64;
            let t = Instant::now();
            for _ in 0..n {
                let s = env.step(Action::Discrete(rng.random_range(0..2)))?;
                if s.terminated || s.truncated {
                    env.reset(None);
                }
            }
            report("raw CartPole-v1 (1 env)", n, t.elapsed().as_secs_f64(), "");
            let mut venv = VecEnv::new(8, || imitate_envs::make("CartPole-v1"))?;
            venv.reset(a.seed);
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
        }
        Item::Ppo => {
            let mut ppo = Ppo::new("CartPole-v1", PpoConfig::default(), a.seed, a.steps)?;
            let t = Instant::now();
            while ppo.env_steps() < a.steps {
                Trainer::iterate(&mut ppo)?;
            }
            let ret = ppo.recent_return().unwrap_or(f64::NAN);
            report(
                "PPO CartPole-v1 (default)",
                ppo.env_steps(),
                t.elapsed().as_secs_f64(),
                &format!("final training return {ret:.1}"),
            );
        }
        Item::Gail => {
            let demos = pipeline::load_demos_for(&demos_path()?, "CartPole-v1")?;
            let mut gail = Gail::new(
                "CartPole-v1",
                &demos,
                GailConfig::default(),
                a.seed,
                a.steps,
            )?;
            let t = Instant::now();
            while gail.env_steps() < a.steps {
                gail.iterate()?;
            }
            let ret = gail.generator.recent_return().unwrap_or(f64::NAN);
            report(
                "GAIL CartPole-v1 (default)",
                gail.env_steps(),
                t.elapsed().as_secs_f64(),
                &format!("final training return {ret:.1}"),
            );
        }
        Item::GailToScore => {
            let demos = pipeline::load_demos_for(&demos_path()?, "CartPole-v1")?;
            let random = eval::evaluate_random("CartPole-v1", 100, 1)?.mean_return;
            let expert = demos.meta.expert_return;
            let budget = 200_000;
            let mut gail = Gail::new("CartPole-v1", &demos, GailConfig::default(), a.seed, budget)?;
            let (mut train_secs, mut eval_secs) = (0.0, 0.0);
            let mut reached = None;
            while gail.env_steps() < budget {
                let t = Instant::now();
                gail.iterate()?;
                train_secs += t.elapsed().as_secs_f64();
                // Check every 10 iterations (2560 steps) with 10 greedy episodes.
                if gail.generator.iteration() % 10 == 0 {
                    let t = Instant::now();
                    let s = eval::evaluate(gail.generator.actor(), "CartPole-v1", 10, 1, true)?;
                    eval_secs += t.elapsed().as_secs_f64();
                    let score = eval::normalized_score(s.mean_return, expert, random);
                    if score >= 0.95 {
                        reached = Some((gail.env_steps(), score));
                        break;
                    }
                }
            }
            match reached {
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
        }
    }
    Ok(())
}

/// Seconds `trainer` takes to run until it has taken `steps` more environment steps, and how many
/// it took.
fn time_until(trainer: &mut dyn Trainer, steps: u64) -> Result<(u64, f64)> {
    let (start, t) = (trainer.env_steps(), Instant::now());
    while trainer.env_steps() < start + steps {
        trainer.iterate()?;
    }
    Ok((trainer.env_steps() - start, t.elapsed().as_secs_f64()))
}

/// The `mujoco` item. GAIL learns from 20 demonstrations of a short PPO run (throughput does
/// not depend on their quality), with the learner settings `imitate reproduce` uses.
fn mujoco(seed: u64) -> Result<()> {
    for (id, raw_steps, steps) in [
        ("HalfCheetah-v5", 200_000u64, 50_000u64),
        ("Humanoid-v5", 50_000, 20_000),
    ] {
        let mut env = imitate_envs::make(id)?;
        let dim = env.action_space().flat_dim();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        env.reset(Some(seed));
        let mut act = vec![0.0f32; dim];
        let t = Instant::now();
        for _ in 0..raw_steps {
            act.iter_mut()
                .for_each(|x| *x = rng.random_range(-0.4..=0.4f32));
            let s = env.step(Action::Continuous(&act))?;
            if s.terminated || s.truncated {
                env.reset(None);
            }
        }
        let raw_secs = t.elapsed().as_secs_f64();
        report(
            &format!("raw {id} (1 env)"),
            raw_steps,
            raw_secs,
            "random actions",
        );
        let raw_rate = raw_steps as f64 / raw_secs;

        let mut ppo = Ppo::new(id, PpoConfig::mujoco(), seed, steps)?;
        let (n, secs) = time_until(&mut ppo, steps)?;
        report(&format!("PPO {id} (mujoco)"), n, secs, "");

        let tmp = tempfile::tempdir()?;
        let mut cfg = ExpertConfig::ppo(id, seed, 4096, PpoConfig::mujoco());
        cfg.eval_episodes = 1;
        pipeline::train_expert(
            cfg,
            &tmp.path().join("policy"),
            OutputMode::default(),
            &mut |_| {},
        )?;
        let demos_path = tmp.path().join("demos.npz");
        pipeline::record_demos(
            &tmp.path().join("policy"),
            20,
            seed,
            false,
            &demos_path,
            true,
        )?;
        let demos = pipeline::load_demos_for(&demos_path, id)?;
        for method in [Method::Gail, Method::GailNorm] {
            let (name, cfg) = (method.name(), adversarial(method, PpoConfig::mujoco())?);
            let mut gail = Gail::new(id, &demos, cfg, seed, steps)?;
            let (n, secs) = time_until(&mut gail, steps)?;
            report(
                &format!("{name} {id} (mujoco)"),
                n,
                secs,
                &format!("{:.2} x raw stepping", n as f64 / secs / raw_rate),
            );
        }

        let sac_steps = if id == "Humanoid-v5" { 1_000 } else { 3_000 };
        sac(id, sac_steps, seed)?;
    }
    Ok(())
}

/// SAC's gradient-step phase (after 1000 random steps), CleanRL's 256x256 networks.
fn sac(id: &str, steps: u64, seed: u64) -> Result<()> {
    use imitate::rl::{Sac, SacConfig};
    let cfg = SacConfig {
        learning_starts: 1_000,
        steps_per_iteration: 1_000,
        ..SacConfig::default()
    };
    let mut sac = Sac::new(id, cfg, seed)?;
    sac.iterate()?;
    let (n, secs) = time_until(&mut sac, steps)?;
    report(
        &format!("SAC {id} (default)"),
        n,
        secs,
        "one gradient step per env step, batch 256",
    );
    Ok(())
}

/// The `adam` item: the optimiser step alone, on gradients of a fixed batch; first with every
/// unit alive, then with half the first layer's units dead (their gradients 0), after their
/// moments have had 1000 steps to decay into the subnormal range, as in a long SAC run.
fn adam(seed: u64) -> Result<()> {
    use candle_core::Tensor;
    use imitate::nn::{Activation, Adam, AdamConfig, Mlp, MlpSpec, ParamStore};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut store = ParamStore::new();
    let spec = MlpSpec {
        input: 365,
        hidden: vec![256, 256],
        output: 1,
        activation: Activation::Relu,
    };
    let q1 = Mlp::new(&mut store, "q1", &spec, 1.0, &mut rng)?;
    let q2 = Mlp::new(&mut store, "q2", &spec, 1.0, &mut rng)?;
    let dev = imitate::nn::device();
    let x = Tensor::randn(0f32, 1.0, (256, 365), &dev)?;
    let grads = || -> Result<_> {
        let loss = (q1.forward(&x)?.sqr()?.mean_all()? + q2.forward(&x)?.sqr()?.mean_all()?)?;
        Ok(loss.backward()?)
    };
    let mut opt = Adam::new(&store, AdamConfig::with_lr(3e-4));
    let params = store.num_params();
    let n = 2_000u64;
    let time = |opt: &mut Adam, what: &str, g: &candle_core::backprop::GradStore| -> Result<()> {
        let t = Instant::now();
        for _ in 0..n {
            opt.step(g)?;
        }
        let secs = t.elapsed().as_secs_f64();
        println!(
            "{:<32} {:>10.1} M params/s  {params} params  {:>7.3} ms per step  peak {:>6.1} MiB  {what}",
            "Adam step (SAC Humanoid Q)",
            (params as f64 * n as f64) / secs / 1e6,
            secs / n as f64 * 1e3,
            peak_mib().unwrap_or(f64::NAN)
        );
        Ok(())
    };
    time(&mut opt, "every unit alive", &grads()?)?;
    // Kill half of each first layer's units: a bias of -1000 keeps them below 0.
    for (name, var) in store.vars() {
        if name.ends_with("l0.bias") {
            let mut b = var.as_tensor().to_vec1::<f32>()?;
            b.iter_mut().step_by(2).for_each(|v| *v = -1000.0);
            var.set(&Tensor::from_vec(b, var.dims(), &dev)?)?;
        }
    }
    let dead = grads()?;
    for _ in 0..1_000 {
        opt.step(&dead)?;
    }
    time(&mut opt, "half the first layer's units dead", &dead)?;
    Ok(())
}

/// The `kernels` item: `(m, k, n)` products as a layer's forward `x wᵀ` and backward `g w`,
/// `xᵀ g` see them, on each kernel path. The path in force is restored afterwards.
fn kernels(seed: u64) -> Result<()> {
    use candle_core::Tensor;
    use imitate::nn::{kernel_path, matmul, set_kernel_path, KernelPath};
    let before = kernel_path()?;
    let dev = imitate::nn::device();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut random = |r: usize, c: usize| -> Result<Tensor> {
        let v: Vec<f32> = (0..r * c).map(|_| rng.random_range(-1.0..1.0)).collect();
        Ok(Tensor::from_vec(v, (r, c), &dev)?)
    };
    // (batch, fan_in, fan_out): CartPole's PPO layer, SAC's Humanoid first and hidden layers.
    for (b, i, o) in [(256, 64, 64), (256, 365, 256), (256, 256, 256)] {
        let (x, w, g) = (random(b, i)?, random(o, i)?.t()?, random(b, o)?);
        let (wt, xt) = (w.t()?, x.t()?);
        let flops = 3.0 * 2.0 * (b * i * o) as f64;
        let mut line = format!("{:<32}", format!("matmul {b}x{i}x{o} fwd+bwd"));
        for path in [KernelPath::Native, KernelPath::Reproducible] {
            set_kernel_path(path);
            let reps = (2e9 / flops).ceil() as usize;
            let t = Instant::now();
            for _ in 0..reps {
                matmul(&x, &w)?;
                matmul(&g, &wt)?;
                matmul(&xt, &g)?;
            }
            let gflops = flops * reps as f64 / t.elapsed().as_secs_f64() / 1e9;
            line += &format!(" {:>7.1} GFLOP/s {:<13}", gflops, path.name());
        }
        println!("{line} ({})", imitate::nn::kernels::isa());
    }
    set_kernel_path(before);
    Ok(())
}

/// Trains a CartPole expert and records 50 demonstrations in `dir`.
fn make_demos(dir: &std::path::Path, seed: u64) -> Result<PathBuf> {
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

/// The registry's configuration of an adversarial `method` with `ppo` as its learner.
fn adversarial(method: Method, ppo: PpoConfig) -> Result<GailConfig> {
    method
        .gail_config(ppo)
        .with_context(|| format!("{method} is not adversarial"))
}
