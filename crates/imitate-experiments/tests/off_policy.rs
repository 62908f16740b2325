//! DAC and SQIL on SAC (`--algo dac`, `--algo sqil`): exact resume, what they write, and what
//! they refuse. On LunarLanderContinuous-v3 (Box2D, so without MuJoCo), whose episodes
//! terminate: DAC's absorbing states are exercised.

mod common;
use imitate::imitation::dac::{Dac, DacConfig};
use imitate::imitation::sqil::{Sqil, SqilConfig};
use imitate::imitation::{Demonstrations, Method};
use imitate::rl::SacConfig;
use imitate_experiments::pipeline::{self, OutputMode, TrainConfig};
use imitate_experiments::run;
use std::path::{Path, PathBuf};

const ENV: &str = "LunarLanderContinuous-v3";

/// `episodes` greedy episodes of `env`'s committed expert, recorded in `dir`.
fn expert_episodes(env: &str, episodes: usize, dir: &Path) -> (PathBuf, Demonstrations) {
    let expert = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../experts")
        .join(env);
    let p = dir.join("demos.npz");
    let d = pipeline::record_demos(&expert, episodes, 0, false, &p, false).expect("demos");
    (p, d)
}

/// Two greedy episodes of the committed expert.
fn demos(dir: &Path) -> (PathBuf, Demonstrations) {
    expert_episodes(ENV, 2, dir)
}

fn small_sac() -> SacConfig {
    SacConfig {
        learning_starts: 300,
        batch_size: 32,
        hidden: vec![32, 32],
        steps_per_iteration: 100,
        ..SacConfig::default()
    }
}

fn small_dac() -> DacConfig {
    DacConfig {
        sac: small_sac(),
        disc_hidden: vec![16],
        disc_batch_size: 32,
        disc_every: 2,
        ..DacConfig::default()
    }
}

/// `imitate train --algo dac` end to end: the configuration recorded, the discriminator's
/// columns in every row (before learning starts too), a policy saved and evaluated.
#[test]
fn a_dac_run_records_its_discriminator_and_saves_a_policy() {
    let tmp = tempfile::tempdir().expect("tmp");
    let (p, _) = demos(tmp.path());
    let mut config = TrainConfig::for_method(Method::Dac, ENV, p, 1, 600, Default::default());
    config.dac = Some(small_dac());
    config.eval_episodes = 2;
    let out = tmp.path().join("dac");
    let o = pipeline::train_imitation(config, &out, OutputMode::default(), &mut |_| {})
        .expect("dac run");
    assert_eq!(o.env_steps, 600);
    let saved: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("config.json")).unwrap()).unwrap();
    assert_eq!(saved["method"], "dac");
    assert_eq!(saved["dac"]["grad_penalty"], 10.0);
    assert_eq!(saved["dac"]["absorbing"], true);
    assert_eq!(saved["dac"]["reward"], "logit");
    assert!(saved.get("gail").is_none_or(|g| g.is_null()), "{saved}");
    let text = std::fs::read_to_string(out.join(run::METRICS)).expect("metrics");
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().expect("header").split(',').collect();
    for col in [
        "disc_loss",
        "disc_acc_expert",
        "disc_acc_policy",
        "grad_norm_disc",
        "disc_grad_penalty",
        "disc_input_grad_norm",
        "absorbing_reward",
        "q_loss",
        "ep_return_mean",
    ] {
        assert!(header.contains(&col), "{col} missing from {header:?}");
    }
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 6);
    assert!(rows.iter().all(|r| r.len() == header.len()));
    let acc = header.iter().position(|&c| c == "disc_acc_policy").unwrap();
    assert_eq!(
        rows[0][acc], "",
        "no discriminator step before learning starts"
    );
    assert!(!rows[5][acc].is_empty());
    let meta: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("policy.json")).unwrap()).unwrap();
    assert_eq!(meta["algo"], "dac");
    let (wall, cpu) = (meta["wall_seconds"].as_f64(), meta["cpu_seconds"].as_f64());
    assert!(
        cpu.zip(wall).is_some_and(|(c, w)| c > 0.0 && c <= w + 0.01),
        "{meta}"
    );
    assert_eq!(o.eval.episodes, 2);
    assert!(o.eval.mean_return.is_finite());
}

/// DAC and SQIL refuse demonstrations of another task (LunarLanderContinuous-v3's on
/// CartPole-v1, where they run discrete SAC), and need a configuration of their own.
#[test]
fn off_policy_methods_refuse_foreign_demonstrations_and_configurations() {
    let tmp = tempfile::tempdir().expect("tmp");
    let (_, d) = demos(tmp.path());
    let err = Dac::new("CartPole-v1", &d, small_dac(), 0)
        .err()
        .expect("refused");
    assert!(err.to_string().contains("do not fit CartPole-v1"), "{err}");
    let err = Sqil::new("CartPole-v1", &d, SqilConfig::default(), 0)
        .err()
        .expect("refused");
    assert!(err.to_string().contains("do not fit CartPole-v1"), "{err}");
    let mut c = TrainConfig::for_method(
        Method::Sqil,
        ENV,
        "d.npz".into(),
        0,
        100,
        Default::default(),
    );
    c.dac = Some(DacConfig::default());
    let err = c.validate().expect_err("two configurations");
    assert!(
        err.to_string().contains("`sqil` configuration only"),
        "{err}"
    );
    let mut c =
        TrainConfig::for_method(Method::Dac, ENV, "d.npz".into(), 0, 100, Default::default());
    c.dac.as_mut().unwrap().disc_every = 0;
    let err = c.validate().expect_err("disc_every 0");
    assert!(err.to_string().contains("--disc-every"), "{err}");
}

/// Exact resume, on MuJoCo tasks (a Box2D world cannot be saved, so LunarLander's running
/// episode would restart on resume).
#[cfg(feature = "mujoco")]
mod resume {
    use super::*;
    use crate::common::metrics_without_time;
    use imitate::divergence::DivergenceGuard;
    use imitate::imitation::residual_state_norm::NormMode;
    use imitate::trainer::Trainer;
    use imitate_experiments::run::RunDir;

    /// Trains `make()` to 900 steps straight, and to 500, then (a fresh learner, from the
    /// checkpoint) to 700, then (another) to 900: the metrics and every checkpoint tensor and
    /// field agree. Two stops, since each resume replays the history the one before left.
    fn resumes_exactly<T: Trainer>(make: impl Fn() -> T) {
        let tmp = tempfile::tempdir().expect("tmp");
        let guard = DivergenceGuard::DEFAULT;
        let straight = RunDir::open(&tmp.path().join("a"), false, false).expect("open");
        let mut a = make();
        run::train(&mut a, &straight, 900, 2, false, &guard, &mut |_| {}).expect("train");
        let path = tmp.path().join("b");
        let first = RunDir::open(&path, false, false).expect("open");
        let mut b = make();
        run::train(&mut b, &first, 500, 2, false, &guard, &mut |_| {}).expect("to 500");
        drop(first);
        let resume_to = |to: u64| {
            let cont = RunDir::open(&path, false, true).expect("resume");
            let mut c = make();
            run::train(&mut c, &cont, to, 2, true, &guard, &mut |_| {}).expect("resumed");
            c
        };
        resume_to(700);
        let c = resume_to(900);
        assert_eq!(
            metrics_without_time(&tmp.path().join("a")),
            metrics_without_time(&path)
        );
        let (ta, sa) = a.checkpoint().expect("a").into_parts();
        let (tc, sc) = c.checkpoint().expect("c").into_parts();
        assert_eq!(sa, sc);
        assert_eq!(ta.len(), tc.len());
        for (k, t) in &ta {
            let x = t.flatten_all().unwrap().to_vec1::<f32>().unwrap();
            let y = tc[k].flatten_all().unwrap().to_vec1::<f32>().unwrap();
            assert_eq!(x, y, "{k}");
        }
    }

    /// DAC's discriminator, its optimiser and its pacing come back with SAC's state, on
    /// Humanoid-v5 (whose falls under random actions end episodes in terminal states: absorbing
    /// pairs are drawn) from one episode of its committed expert, the discriminator's states
    /// normalized with that episode's statistics (recomputed, not saved, on resume).
    #[test]
    fn dac_stopped_and_resumed_equals_straight_through() {
        let tmp = tempfile::tempdir().expect("tmp");
        let env = "Humanoid-v5";
        let (_, d) = expert_episodes(env, 1, tmp.path());
        let config = || DacConfig {
            state_norm: NormMode::Zscore,
            ..small_dac()
        };
        let mut probe = Dac::new(env, &d, config(), 4).expect("dac");
        for _ in 0..5 {
            probe.iterate().expect("iterate");
        }
        assert!(
            probe.sac.replay.terminals() > 0,
            "no terminal transition to test"
        );
        resumes_exactly(|| Dac::new(env, &d, config(), 4).expect("dac"));
    }

    /// `imitate train --resume --steps N`: a finished 500-step SQIL run on HalfCheetah-v5
    /// trained on to 900 equals one run straight to 900 (SAC's training does not depend on the
    /// budget), and records its new budget; DAgger's `--rounds` is refused for it.
    #[test]
    fn a_finished_run_resumed_to_a_larger_budget_equals_one_straight_through() {
        use pipeline::NewBudget;
        let tmp = tempfile::tempdir().expect("tmp");
        let env = "HalfCheetah-v5";
        let (p, _) = expert_episodes(env, 1, tmp.path());
        let config = |steps: u64| TrainConfig {
            sqil: Some(SqilConfig {
                sac: small_sac(),
                ..SqilConfig::default()
            }),
            eval_episodes: 1,
            checkpoint_every: 2,
            ..TrainConfig::for_method(Method::Sqil, env, p.clone(), 3, steps, Default::default())
        };
        let train = |steps: u64, dir: &Path| {
            pipeline::train_imitation(config(steps), dir, OutputMode::default(), &mut |_| {})
                .expect("train")
        };
        let (straight, extended) = (tmp.path().join("a"), tmp.path().join("b"));
        let a = train(900, &straight);
        assert_eq!(train(500, &extended).env_steps, 500);
        let resume = |b| pipeline::resume_imitation(&extended, b, Default::default(), &mut |_| {});
        let err = resume(NewBudget::Rounds(3))
            .expect_err("rounds")
            .to_string();
        assert!(err.contains("--rounds is for DAgger runs"), "{err}");
        let b = resume(NewBudget::Steps(900)).expect("resumed");
        assert_eq!(b.env_steps, 900);
        assert_eq!(a.eval.mean_return, b.eval.mean_return);
        assert_eq!(
            metrics_without_time(&straight),
            metrics_without_time(&extended)
        );
        let saved: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(extended.join(run::CONFIG)).expect("config"),
        )
        .expect("json");
        assert_eq!(saved["total_steps"], 900);
    }

    /// SQIL keeps nothing but SAC's state (with absorbing states, their reward comes from the
    /// replay buffer's counts); on LunarLanderContinuous-v3 from one episode of its committed expert,
    /// which lands (a terminal transition), beside the random actions' crashes, so the
    /// absorbing reward is strictly between 0 and 1.
    #[test]
    fn sqil_stopped_and_resumed_equals_straight_through() {
        let tmp = tempfile::tempdir().expect("tmp");
        let env = "LunarLanderContinuous-v3";
        let (_, d) = expert_episodes(env, 1, tmp.path());
        assert!(
            d.terminated.iter().any(|&t| t),
            "the expert's episode ends terminal"
        );
        let config = SqilConfig {
            sac: small_sac(),
            absorbing: true,
            ..SqilConfig::default()
        };
        let mut probe = Sqil::new(env, &d, config.clone(), 4).expect("sqil");
        let mut row = probe.iterate().expect("iterate");
        for _ in 0..4 {
            row = probe.iterate().expect("iterate");
        }
        let r_a = row.get("absorbing_reward").expect("column");
        assert!(r_a > 0.0 && r_a < 1.0, "{r_a}");
        resumes_exactly(|| Sqil::new(env, &d, config.clone(), 4).expect("sqil"));
    }
}
