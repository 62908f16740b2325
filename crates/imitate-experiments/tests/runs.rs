//! Run directories: determinism, exact resumption, refusing to clobber, checkpoints.

mod common;
use common::metrics_without_time;
use imitate::divergence::DivergenceGuard;
use imitate::imitation::gail::{Gail, GailConfig};
use imitate::imitation::Method;
use imitate::rl::{Ppo, PpoConfig};
use imitate::Error;
use imitate_experiments::pipeline::{self, OutputMode, TrainConfig};
use imitate_experiments::run::{self, RunDir};
use std::path::Path;

fn small_demos(dir: &Path) -> std::path::PathBuf {
    let cfg = pipeline::ExpertConfig {
        env_id: "CartPole-v1".into(),
        seed: 3,
        total_steps: 4096,
        eval_episodes: 2,
        checkpoint_every: 0,
        ppo: Some(PpoConfig::default()),
        sac: None,
        divergence: Default::default(),
        reward: None,
        imitate_version: imitate::VERSION.into(),
    };
    pipeline::train_expert(cfg, &dir.join("expert"), OutputMode::default(), &mut |_| {})
        .expect("expert");
    let p = dir.join("demos.npz");
    pipeline::record_demos(&dir.join("expert"), 4, 0, false, &p, false).expect("demos");
    p
}

fn gail(demos: &Path, seed: u64, total: u64) -> Gail {
    gail_with(demos, seed, total, GailConfig::default())
}

fn gail_with(demos: &Path, seed: u64, total: u64, cfg: GailConfig) -> Gail {
    let d = pipeline::load_demos_for(demos, "CartPole-v1").expect("demos");
    Gail::new("CartPole-v1", &d, cfg, seed, total).expect("gail")
}

#[test]
fn same_seed_gives_identical_metrics_and_other_seeds_differ() {
    let tmp = tempfile::tempdir().expect("tmp");
    let demos = small_demos(tmp.path());
    for (name, seed) in [("a", 1), ("b", 1), ("c", 2)] {
        let run = RunDir::open(&tmp.path().join(name), false, false).expect("open");
        run::train(
            &mut gail(&demos, seed, 5120),
            &run,
            5120,
            0,
            false,
            &DivergenceGuard::DEFAULT,
            &mut |_| {},
        )
        .expect("train");
    }
    let a = metrics_without_time(&tmp.path().join("a"));
    assert_eq!(a.len(), 21, "header + 20 iterations");
    assert_eq!(a, metrics_without_time(&tmp.path().join("b")));
    assert_ne!(a, metrics_without_time(&tmp.path().join("c")));
}

#[test]
fn a_stopped_and_resumed_run_equals_one_run_straight_through() {
    let tmp = tempfile::tempdir().expect("tmp");
    let demos = small_demos(tmp.path());
    let total = 6144;
    let straight = RunDir::open(&tmp.path().join("straight"), false, false).expect("open");
    run::train(
        &mut gail(&demos, 5, total),
        &straight,
        total,
        4,
        false,
        &DivergenceGuard::DEFAULT,
        &mut |_| {},
    )
    .expect("train");

    // A run that crashed after 10 iterations, whose last checkpoint is from iteration 8:
    // resuming drops the 2 rows after the checkpoint and redoes them.
    let path = tmp.path().join("resumed");
    let first = RunDir::open(&path, false, false).expect("open");
    run::train(
        &mut gail(&demos, 5, total),
        &first,
        2048,
        4,
        false,
        &DivergenceGuard::DEFAULT,
        &mut |_| {},
    )
    .expect("to 8");
    let ckpt = path.join(run::CHECKPOINT);
    let at8 = std::fs::read(&ckpt).expect("checkpoint");
    // The run stops (its directory's lock is released) before it resumes.
    drop(first);
    let cont = RunDir::open(&path, false, true).expect("resume");
    run::train(
        &mut gail(&demos, 5, total),
        &cont,
        2560,
        4,
        true,
        &DivergenceGuard::DEFAULT,
        &mut |_| {},
    )
    .expect("to 10");
    assert_eq!(metrics_without_time(&path).len(), 11);
    std::fs::write(&ckpt, at8).expect("crash: the newest checkpoint is from iteration 8");
    drop(cont);
    let again = RunDir::open(&path, false, true).expect("resume");
    run::train(
        &mut gail(&demos, 5, total),
        &again,
        total,
        4,
        true,
        &DivergenceGuard::DEFAULT,
        &mut |_| {},
    )
    .expect("rest");
    assert_eq!(
        metrics_without_time(&tmp.path().join("straight")),
        metrics_without_time(&path)
    );
}

/// The `cpu_seconds` column of `dir`'s metrics (the fourth), with `wall_seconds` beside it.
fn clocks_of(dir: &Path) -> Vec<(f64, f64)> {
    let text = std::fs::read_to_string(dir.join(run::METRICS)).expect("metrics");
    let mut lines = text.lines();
    assert!(lines
        .next()
        .expect("header")
        .starts_with("iteration,env_steps,wall_seconds,cpu_seconds,"));
    lines
        .map(|l| {
            let c: Vec<f64> = l
                .split(',')
                .take(4)
                .map(|x| x.parse().expect("a number"))
                .collect();
            (c[2], c[3])
        })
        .collect()
}

/// Trains `path`'s GAIL run (seed 5) on to `steps`, resuming it if `resume`.
fn train_to(demos: &Path, path: &Path, steps: u64, resume: bool) {
    let dir = RunDir::open(path, false, resume).expect("open");
    let guard = &DivergenceGuard::DEFAULT;
    run::train(
        &mut gail(demos, 5, 3072),
        &dir,
        steps,
        4,
        resume,
        guard,
        &mut |_| {},
    )
    .expect("train");
}

/// Every row logs the training thread's CPU seconds, which grow, never pass the wall clock, and
/// carry on across a resume. A run begun before CPU time was logged (no column, no checkpoint
/// field) resumes without one instead of failing on its header.
#[test]
fn cpu_time_is_logged_carried_across_a_resume_and_left_out_of_a_run_begun_without_it() {
    let tmp = tempfile::tempdir().expect("tmp");
    let demos = small_demos(tmp.path());
    let path = tmp.path().join("run");
    train_to(&demos, &path, 2048, false);
    train_to(&demos, &path, 3072, true);
    let clocks = clocks_of(&path);
    assert_eq!(clocks.len(), 12);
    assert!(clocks[0].1 > 0.0, "{clocks:?}");
    for w in clocks.windows(2) {
        assert!(w[1].1 >= w[0].1 && w[1].0 >= w[0].0, "{clocks:?}");
    }
    for (wall, cpu) in &clocks {
        assert!(cpu <= &(wall + 0.01), "{clocks:?}");
    }

    let old = tmp.path().join("old");
    train_to(&demos, &old, 2048, false);
    let metrics = old.join(run::METRICS);
    let text = std::fs::read_to_string(&metrics).expect("metrics");
    let without: Vec<String> = text
        .lines()
        .map(|l| {
            let mut c: Vec<&str> = l.split(',').collect();
            c.remove(3);
            c.join(",")
        })
        .collect();
    std::fs::write(&metrics, without.join("\n") + "\n").expect("write");
    let dir = RunDir::open(&old, false, true).expect("open");
    let ck = dir.load_checkpoint().expect("checkpoint");
    let mut state = ck.state.as_object().expect("object").clone();
    assert!(state.remove("cpu_seconds").is_some());
    dir.save_checkpoint(imitate::checkpoint::Checkpoint {
        tensors: ck.tensors,
        state,
    })
    .expect("save");
    drop(dir);
    train_to(&demos, &old, 3072, true);
    let text = std::fs::read_to_string(&metrics).expect("metrics");
    assert_eq!(text.lines().count(), 13);
    assert!(
        text.starts_with("iteration,env_steps,wall_seconds,ep_return_mean,"),
        "{text}"
    );
    let ck = RunDir::open(&old, false, true)
        .expect("open")
        .load_checkpoint()
        .expect("ck");
    assert!(ck.state.get("cpu_seconds").is_none(), "{}", ck.state);
}

/// Trains `cfg` for 4,096 steps straight through and in two parts (stopped at 1,536 steps,
/// checkpoint every 3 iterations), and asserts the metrics agree; the header must name
/// `columns`.
fn resumes_exactly(cfg: GailConfig, columns: &[&str]) {
    let tmp = tempfile::tempdir().expect("tmp");
    let demos = small_demos(tmp.path());
    let total = 4096;
    let mk = || gail_with(&demos, 8, total, cfg.clone());
    let straight = RunDir::open(&tmp.path().join("straight"), false, false).expect("open");
    let guard = DivergenceGuard::DEFAULT;
    run::train(&mut mk(), &straight, total, 3, false, &guard, &mut |_| {}).expect("train");
    let path = tmp.path().join("resumed");
    let first = RunDir::open(&path, false, false).expect("open");
    run::train(&mut mk(), &first, 1536, 3, false, &guard, &mut |_| {}).expect("part 1");
    drop(first);
    let again = RunDir::open(&path, false, true).expect("resume");
    run::train(&mut mk(), &again, total, 3, true, &guard, &mut |_| {}).expect("part 2");
    let a = metrics_without_time(&tmp.path().join("straight"));
    for c in columns {
        assert!(a[0].contains(c), "{c} in {}", a[0]);
    }
    assert_eq!(a, metrics_without_time(&path));
}

#[test]
fn gail_norm_resumes_exactly_with_its_statistics_and_windows() {
    resumes_exactly(
        Method::GailNorm
            .gail_config(PpoConfig::default())
            .expect("adversarial"),
        &["norm_input_absmax", "grad_norm/disc.wq"],
    );
}

/// The tuned options together: the gradient penalty's interpolation weights come from the
/// same stream, the spectral normalization's raw weights and singular vectors are restored, the
/// replay holds flagged states and absorbing pairs, the statistics skip them.
#[test]
fn gail_with_a_gradient_penalty_spectral_norm_and_absorbing_states_resumes_exactly() {
    use imitate::imitation::adversarial::RewardForm;
    use imitate::imitation::residual_state_norm::{NormMode, StateNormConfig};
    let cfg = GailConfig {
        grad_penalty: 10.0,
        spectral_norm: true,
        absorbing: true,
        reward: RewardForm::Logit,
        state_norm: StateNormConfig {
            mode: NormMode::Zscore,
            ..StateNormConfig::default()
        },
        ..GailConfig::default()
    };
    resumes_exactly(
        cfg,
        &[
            "disc_grad_penalty",
            "disc_input_grad_norm",
            "absorbing_reward",
            "norm_input_absmax",
        ],
    );
}

/// AIRL with absorbing states: its two networks, their optimiser and the replay buffer of
/// transition rows (absorbing rows among them) resume exactly; the policy's `log pi` is
/// recomputed from the restored policy.
#[test]
fn airl_with_absorbing_states_resumes_exactly() {
    let cfg = GailConfig {
        absorbing: true,
        ..Method::Airl
            .gail_config(PpoConfig::default())
            .expect("adversarial")
    };
    resumes_exactly(
        cfg,
        &[
            "airl_reward_mean",
            "absorbing_reward",
            "grad_norm/disc_h.l0",
        ],
    );
}

#[test]
fn normalization_statistics_of_the_wrong_size_are_rejected() {
    let tmp = tempfile::tempdir().expect("tmp");
    // A policy whose saved statistics have 3 features, for CartPole's 4.
    let ppo = Ppo::new("CartPole-v1", PpoConfig::default(), 0, 1000).expect("ppo");
    let mut actor = ppo.into_actor();
    let t = imitate::nn::InputTransform::new(vec![1.0; 3], vec![0.0; 3]).expect("t");
    actor.set_input_transform(Some(t));
    let meta = imitate::policy::PolicyMeta {
        env_id: "CartPole-v1".into(),
        spec: actor.spec.clone(),
        algo: "gail-2".into(),
        preset: None,
        seed: 0,
        env_steps: 0,
        wall_seconds: 0.0,
        cpu_seconds: None,
        expert_return: Some(500.0),
        eval_return: None,
        imitate_version: imitate::VERSION.into(),
        source: None,
    };
    actor.save(tmp.path(), &meta).expect("save");
    let err = imitate::policy::Actor::load(tmp.path())
        .err()
        .expect("rejected")
        .to_string();
    assert!(
        err.contains("normalization statistics") && err.contains("policy.safetensors"),
        "{err}"
    );

    // A GAIL checkpoint whose statistics are for another observation size.
    let demos = small_demos(tmp.path());
    let g = gail_with(
        &demos,
        1,
        1000,
        imitate::imitation::Method::GailNorm
            .gail_config(imitate::rl::PpoConfig::default())
            .expect("adversarial"),
    );
    let (tensors, mut state) = imitate::trainer::Trainer::checkpoint(&g)
        .expect("checkpoint")
        .into_parts();
    state["norm"]["center"] = serde_json::json!([0.0, 0.0]);
    let mut h = gail_with(
        &demos,
        1,
        1000,
        imitate::imitation::Method::GailNorm
            .gail_config(imitate::rl::PpoConfig::default())
            .expect("adversarial"),
    );
    let err = imitate::trainer::Trainer::restore(
        &mut h,
        &imitate::checkpoint::Restore::new(&tensors, &state, Path::new("ckpt.safetensors")),
    )
    .expect_err("rejected")
    .to_string();
    assert!(
        err.contains("norm") && err.contains("ckpt.safetensors"),
        "{err}"
    );
}

#[test]
fn an_existing_run_is_refused_unless_force_or_resume() {
    let tmp = tempfile::tempdir().expect("tmp");
    let path = tmp.path().join("run");
    let run = RunDir::open(&path, false, false).expect("open");
    run.write_config(&serde_json::json!({"x": 1}))
        .expect("config");
    // A finished run without a checkpoint (as BC leaves).
    std::fs::write(path.join(imitate::policy::POLICY_META), "{}").expect("policy");
    // While it is open, every other open is refused naming this process, --force included,
    // and nothing is deleted.
    let me = format!("pid {}: ", std::process::id());
    for (force, resume) in [(false, false), (true, false), (false, true)] {
        let err = RunDir::open(&path, force, resume).err().expect("in use");
        assert!(matches!(err, Error::InUse { .. }), "{err}");
        assert!(err.to_string().contains(&me), "{err}");
    }
    assert!(path.join(run::CONFIG).exists(), "nothing was deleted");
    drop(run);
    let err = RunDir::open(&path, false, false).err().expect("refused");
    assert!(matches!(err, Error::RunExists(_)));
    assert!(err.to_string().contains("--force"));
    assert!(path.join(run::CONFIG).exists(), "nothing was deleted");
    let err = RunDir::open(&path, false, true)
        .err()
        .expect("no checkpoint to resume");
    assert!(
        err.to_string().contains("without a checkpoint") && err.to_string().contains("--force"),
        "{err}"
    );
    RunDir::open(&path, true, false).expect("force");
    assert!(!path.join(run::CONFIG).exists(), "force starts afresh");
}

#[test]
fn a_run_stopped_before_its_first_checkpoint_starts_again_without_its_temporaries() {
    let tmp = tempfile::tempdir().expect("tmp");
    let path = tmp.path().join("run");
    {
        // Killed after a few iterations, before its first checkpoint.
        let run = RunDir::open(&path, false, false).expect("open");
        run.write_config(&serde_json::json!({"x": 1}))
            .expect("config");
        run.append_metrics(&imitate::trainer::Row(vec![("iteration".into(), 1.0)]))
            .expect("metrics");
    }
    let stale = path.join(".checkpoint.safetensors.tmp-999999999");
    std::fs::write(&stale, b"half a checkpoint").expect("write");
    let err = RunDir::open(&path, false, true)
        .err()
        .expect("nothing to resume");
    let msg = err.to_string();
    assert!(
        msg.contains("before its first checkpoint") && msg.contains("without --resume"),
        "{msg}"
    );
    assert!(
        path.join(run::CONFIG).exists(),
        "a refused resume deletes nothing"
    );
    let _run = RunDir::open(&path, false, false).expect("a plain rerun starts again");
    assert!(!path.join(run::CONFIG).exists() && !path.join(run::METRICS).exists());
    assert!(!stale.exists(), "the killed write's temporary is removed");
    let err = RunDir::open(&tmp.path().join("none"), false, true)
        .err()
        .expect("no run");
    assert!(err.to_string().contains("no checkpoint"), "{err}");
    assert!(
        !tmp.path().join("none").exists(),
        "a refused resume creates nothing"
    );
}

/// A run records the digest of its demonstrations; resuming it on other demonstrations is
/// refused with nothing written; a run from before digests were kept gets one on resume, with
/// a warning.
#[test]
fn a_run_is_bound_to_the_demonstrations_it_began_with() {
    let tmp = tempfile::tempdir().expect("tmp");
    let demos = small_demos(tmp.path());
    let out = tmp.path().join("run");
    let cfg = TrainConfig {
        checkpoint_every: 1,
        ..TrainConfig::for_method(
            Method::Gail,
            "CartPole-v1",
            demos.clone(),
            0,
            2048,
            PpoConfig::default(),
        )
    };
    pipeline::train_imitation(cfg, &out, OutputMode::default(), &mut |_| {}).expect("train");
    let config = || -> serde_json::Value {
        let text = std::fs::read_to_string(out.join(run::CONFIG)).expect("config");
        serde_json::from_str(&text).expect("json")
    };
    let digest = pipeline::load_demos_for(&demos, "CartPole-v1")
        .expect("demos")
        .digest();
    assert_eq!(digest.len(), 64);
    assert_eq!(config()[run::DEMOS_DIGEST], serde_json::json!(digest));

    // Other demonstrations under the same name: refused, naming the file, nothing written.
    let before = std::fs::read(out.join(run::CONFIG)).expect("config");
    pipeline::record_demos(&tmp.path().join("expert"), 4, 1, false, &demos, true).expect("other");
    let resume = || {
        pipeline::resume_imitation(
            &out,
            pipeline::NewBudget::Saved,
            Default::default(),
            &mut |_| {},
        )
    };
    let err = resume().expect_err("other demonstrations");
    let msg = err.to_string();
    assert!(
        msg.contains("not the ones this run began with") && msg.contains("demos.npz"),
        "{msg}"
    );
    assert_eq!(
        std::fs::read(out.join(run::CONFIG)).expect("config"),
        before
    );

    // A run begun before digests were kept: it gets this file's, and a warning.
    let mut old = config();
    old.as_object_mut()
        .expect("object")
        .remove(run::DEMOS_DIGEST);
    std::fs::write(out.join(run::CONFIG), old.to_string()).expect("write");
    resume().expect("resumes");
    let now = pipeline::load_demos_for(&demos, "CartPole-v1")
        .expect("demos")
        .digest();
    assert_ne!(now, digest);
    assert_eq!(config()[run::DEMOS_DIGEST], serde_json::json!(now));
    let warned = config()[run::WARNINGS]
        .as_array()
        .expect("warnings")
        .iter()
        .any(|w| {
            w.as_str()
                .is_some_and(|w| w.contains("first recorded when this run resumed"))
        });
    assert!(warned, "{}", config());
}

#[test]
fn training_refuses_bad_demonstrations_before_touching_the_output() {
    let tmp = tempfile::tempdir().expect("tmp");
    let bogus = tmp.path().join("bogus.npz");
    std::fs::write(&bogus, b"nope").expect("write");
    let out = tmp.path().join("out");
    let cfg = TrainConfig {
        method: Method::Gail,
        env_id: "CartPole-v1".into(),
        demos: bogus.clone(),
        seed: 0,
        total_steps: 1000,
        eval_episodes: 1,
        checkpoint_every: 0,
        bc: None,
        gail: Some(GailConfig::default()),
        divergence: Default::default(),
        dagger: None,
        dac: None,
        sqil: None,
        expert: None,
        imitate_version: imitate::VERSION.into(),
    };
    let err = pipeline::train_imitation(cfg.clone(), &out, OutputMode::default(), &mut |_| {})
        .expect_err("rejected");
    assert!(err.to_string().contains("bogus.npz"), "{err}");
    assert!(!out.exists(), "no half-made run directory");
    let unknown = TrainConfig {
        env_id: "NoSuchEnv-v0".into(),
        ..cfg
    };
    let err = pipeline::train_imitation(unknown, &out, OutputMode::default(), &mut |_| {})
        .expect_err("rejected");
    assert!(err.to_string().contains("NoSuchEnv-v0") && err.to_string().contains("CartPole-v1"));
}

#[test]
fn ppo_checkpoint_restores_weights_and_counters() {
    let mut a = Ppo::new("CartPole-v1", PpoConfig::default(), 9, 10_000).expect("ppo");
    a.collect().expect("collect");
    let rewards = a.rollout().env_rewards.clone();
    a.update(&rewards).expect("update");
    let (t, s) = a.checkpoint().expect("checkpoint").into_parts();
    let mut b = Ppo::new("CartPole-v1", PpoConfig::default(), 1234, 10_000).expect("ppo");
    b.restore(&imitate::checkpoint::Restore::new(&t, &s, Path::new("mem")))
        .expect("restore");
    assert_eq!(b.env_steps(), a.env_steps());
    for p in [&mut a, &mut b] {
        p.collect().expect("collect");
    }
    assert_eq!(a.rollout().actions, b.rollout().actions);
    assert_eq!(a.rollout().values, b.rollout().values);
    let bad = serde_json::json!({"env_steps": 1});
    let err = b
        .restore(&imitate::checkpoint::Restore::new(
            &t,
            &bad,
            Path::new("ckpt.safetensors"),
        ))
        .expect_err("bad state");
    assert!(err.to_string().contains("ckpt.safetensors"));
}

#[test]
fn nan_rewards_stop_training_with_an_error() {
    let mut p = Ppo::new("CartPole-v1", PpoConfig::default(), 0, 10_000).expect("ppo");
    p.collect().expect("collect");
    let mut r = p.rollout().env_rewards.clone();
    r[3] = f32::NAN;
    let err = p.update(&r).expect_err("NaN reward refused");
    assert!(matches!(err, Error::NonFinite(_)), "{err}");
}

/// The checkpoint's layout (tensor names, JSON fields) is the one every earlier version wrote,
/// so runs checkpointed before the checkpoint mechanism was unified still resume.
#[test]
fn checkpoint_layout_is_the_one_earlier_versions_wrote() {
    use imitate::trainer::Trainer;
    let tmp = tempfile::tempdir().expect("tmp");
    let demos = small_demos(tmp.path());
    let cfg = Method::GailNorm
        .gail_config(PpoConfig::default())
        .expect("adversarial");
    let mut g = gail_with(&demos, 1, 1000, cfg);
    g.iterate().expect("iterate");
    let (tensors, state) = Trainer::checkpoint(&g).expect("checkpoint").into_parts();
    let keys = |v: &serde_json::Value| -> Vec<String> {
        let mut k: Vec<String> = v.as_object().expect("object").keys().cloned().collect();
        k.sort();
        k
    };
    assert_eq!(
        keys(&state),
        ["disc_opt_t", "history", "norm", "ppo", "replay_head"]
    );
    assert_eq!(
        keys(&state["ppo"]),
        [
            "actor_opt_t",
            "critic_opt_t",
            "env_steps",
            "iteration",
            "obs_rms",
            "recent_lengths",
            "recent_returns",
            "rng",
            "venv"
        ]
    );
    for name in [
        "actor/actor.l0.weight",
        "critic/critic.l0.weight",
        "actor_opt/m.actor.l0.weight",
        "critic_opt/v.critic.l0.bias",
        "replay/obs",
        "replay/actions",
        "replay/hist_obs",
        "replay/hist_actions",
        "replay/hist_len",
    ] {
        assert!(tensors.contains_key(name), "{name} in {:?}", tensors.keys());
    }
    assert!(tensors.keys().any(|k| k.starts_with("disc/disc.")));
    assert!(tensors.keys().any(|k| k.starts_with("disc_opt/m.disc.")));
    assert_eq!(tensors["replay/obs"].dims(), &[256, 4]);
}

/// A reproduction resumes a run only if it was begun with the planned settings: a saved
/// run under another discriminator learning rate or budget is refused, naming the field and
/// both values, with nothing trained; other evaluation settings are not a difference.
#[test]
fn a_reproduction_refuses_to_resume_a_run_begun_with_other_settings() {
    let tmp = tempfile::tempdir().expect("tmp");
    let demos = small_demos(tmp.path());
    let out = tmp.path().join("run");
    let planned = TrainConfig {
        eval_episodes: 1,
        ..TrainConfig::for_method(
            Method::Gail,
            "CartPole-v1",
            demos,
            0,
            1024,
            PpoConfig::default(),
        )
    };
    pipeline::train_imitation(planned.clone(), &out, OutputMode::default(), &mut |_| {})
        .expect("train");
    let before = std::fs::read(out.join(run::METRICS)).expect("metrics");
    let resume = |cfg: TrainConfig| imitate_experiments::reproduce::train_resumably(cfg, &out, "c");

    let mut other = planned.clone();
    if let Some(g) = other.gail.as_mut() {
        g.disc_lr = 0.25;
    }
    let msg = resume(other).expect_err("other disc_lr").to_string();
    assert!(
        msg.contains("other settings than planned")
            && msg.contains("gail.disc_lr: ")
            && msg.contains("0.25 planned"),
        "{msg}"
    );
    let longer = TrainConfig {
        total_steps: 2048,
        ..planned.clone()
    };
    let msg = resume(longer).expect_err("other budget").to_string();
    assert!(
        msg.contains("total_steps: 1024 in the run, 2048 planned"),
        "{msg}"
    );
    assert_eq!(
        std::fs::read(out.join(run::METRICS)).expect("metrics"),
        before
    );

    let evaluation = TrainConfig {
        eval_episodes: 2,
        ..planned
    };
    resume(evaluation).expect("the same settings resume");
    let commit = out.join(imitate_experiments::layout::RUN_COMMIT);
    assert_eq!(std::fs::read_to_string(commit).expect("commit"), "c\n");
}

/// A reproduction of the paper's figures counts a finished run only if it was trained with the
/// planned settings: a committed run (its file written before the GAIL variants had names, its
/// demonstrations elsewhere) passes; the same run under another discriminator learning rate, as
/// a changed default would leave it, is refused, naming the run and the setting.
#[test]
fn a_reproduction_refuses_a_finished_run_trained_with_other_settings() {
    use imitate_experiments::layout::{Baseline, Budget, Budgets, Figure, TaskBudget};
    use imitate_experiments::reproduce::{prepare, Scope};
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let tmp = tempfile::tempdir().expect("tmp");
    let budget = TaskBudget {
        expert: root.join("experts/CartPole-v1"),
        preset: imitate::rl::PpoPreset::Default,
        full: 200_000,
        quick: 10_240,
        eval_episodes: 50,
    };
    let budgets = Budgets {
        tasks: [("CartPole-v1".to_string(), budget)].into(),
    };
    let out = tmp.path().join("results");
    let run = out.join("runs/CartPole-v1/gail-norm/full-seed0");
    std::fs::create_dir_all(&run).expect("mkdir");
    let committed = root.join("results/runs/CartPole-v1/gail-norm/full-seed0");
    for f in [imitate::policy::POLICY_META, run::CONFIG] {
        std::fs::copy(committed.join(f), run.join(f)).expect("copy");
    }
    let scope = Scope {
        figures: &[Figure::Fig7],
        baselines: &[Baseline::Paper],
        seeds: 1,
        budget: Budget::Full,
        tasks: &["CartPole-v1".to_string()],
        methods: &[Method::GailNorm],
    };
    let plan = prepare(&scope, &out, &budgets, &|_| {}).expect("plan");
    assert_eq!((plan.total, plan.todo.len()), (1, 0), "finished as planned");

    let path = run.join(run::CONFIG);
    let text = std::fs::read_to_string(&path).expect("config");
    let mut other: serde_json::Value = serde_json::from_str(&text).expect("json");
    other["gail"]["disc_lr"] = serde_json::json!(0.5);
    std::fs::write(&path, other.to_string()).expect("write");
    let msg = prepare(&scope, &out, &budgets, &|_| {})
        .expect_err("other settings")
        .to_string();
    assert!(
        msg.contains("CartPole-v1 gail-norm seed 0 (paper baseline): the finished run")
            && msg.contains("gail.disc_lr: 0.5 in the run, 0.001 planned")
            && msg.contains("move it away"),
        "{msg}"
    );
}
