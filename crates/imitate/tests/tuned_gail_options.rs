//! The tuned-GAIL options of `config.json` (`gail.grad_penalty`, `gail.grad_penalty_target`,
//! `gail.absorbing`, `gail.state_norm.source`): what older files read as, and every bad value or
//! combination refused, naming the field and its flag.

use imitate::imitation::discriminator::DiscKind;
use imitate::imitation::gail::GailConfig;

#[test]
fn files_written_before_the_options_read_as_the_papers_gail() {
    let mut old = serde_json::to_value(GailConfig::default()).expect("json");
    for k in ["grad_penalty", "grad_penalty_target", "absorbing"] {
        assert!(
            old.as_object_mut().expect("object").remove(k).is_some(),
            "{k}"
        );
    }
    let back: GailConfig = serde_json::from_value(old).expect("read back");
    assert_eq!(back.grad_penalty, 0.0);
    assert_eq!(back.grad_penalty_target, 1.0);
    assert!(!back.absorbing);
    assert_eq!(back, GailConfig::default());
}

fn refused(cfg: GailConfig, needles: &[&str]) {
    let err = cfg.validate().expect_err("refused").to_string();
    for n in needles {
        assert!(err.contains(n), "`{n}` in: {err}");
    }
}

#[test]
fn bad_values_and_combinations_are_refused_naming_them() {
    let base = GailConfig::default;
    for v in [-1.0, f64::NAN, f64::INFINITY] {
        refused(
            GailConfig {
                grad_penalty: v,
                ..base()
            },
            &["gail.grad_penalty", "--grad-penalty"],
        );
        refused(
            GailConfig {
                grad_penalty_target: v,
                ..base()
            },
            &["--grad-penalty-target"],
        );
    }
    let attention = || GailConfig {
        disc: DiscKind::Attention,
        history: 4,
        ..base()
    };
    attention().validate().expect("attention alone is fine");
    refused(
        GailConfig {
            grad_penalty: 10.0,
            ..attention()
        },
        &["grad_penalty", "MLP discriminator"],
    );
    refused(
        GailConfig {
            absorbing: true,
            ..attention()
        },
        &["absorbing", "MLP discriminator"],
    );
    let mut undiscounted = GailConfig {
        absorbing: true,
        ..base()
    };
    undiscounted.ppo.gamma = 1.0;
    refused(undiscounted, &["absorbing", "gamma"]);
    GailConfig {
        grad_penalty: 10.0,
        grad_penalty_target: 0.0,
        absorbing: true,
        ..base()
    }
    .validate()
    .expect("the options together");
}

/// The tuned preset of a swept task replaces the discriminator settings it names and nothing
/// else; its sweep is committed; a task without a sweep is an error that names the swept ones.
#[test]
fn tuned_presets_come_from_committed_sweeps_and_unswept_tasks_have_none() {
    use imitate::imitation::adversarial::RewardForm;
    use imitate::imitation::tuned;
    let lunar = tuned::for_task("LunarLander-v3").expect("swept");
    let base = GailConfig {
        disc_lr: 3e-4,
        ..GailConfig::default()
    };
    let g = lunar.apply(base.clone());
    assert_eq!(g.reward, RewardForm::LogOneMinusD);
    assert_eq!(g.disc_updates, 64);
    assert_eq!((g.grad_penalty, g.absorbing), (0.0, false));
    assert_eq!(g.disc_lr, 3e-4, "other fields are the method's");
    assert_eq!(g.ppo, base.ppo);
    g.validate().expect("valid");
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    for t in tuned::TUNED {
        let summary = root.join(t.sweep).join("summary.md");
        assert!(summary.is_file(), "{}: {}", t.task, summary.display());
    }
    let cheetah = tuned::for_task("HalfCheetah-v5").expect("swept");
    let g = cheetah.apply(base.clone());
    assert_eq!((g.reward, g.disc_updates), (RewardForm::Logit, 1));
    assert_eq!(g.ppo.ent_coef, 0.01, "the learner's entropy bonus");
    assert_eq!(
        lunar.apply(base.clone()).ppo.ent_coef,
        base.ppo.ent_coef,
        "a preset without one keeps the learner's"
    );
    let err = tuned::for_task("Humanoid-v5")
        .expect_err("no sweep")
        .to_string();
    assert!(
        err.contains("Humanoid-v5") && err.contains("LunarLander-v3"),
        "{err}"
    );
}

/// Demonstrations of CartPole-v1 made up for the test: `n` states spread over every feature.
fn made_up_demos(n: usize) -> imitate::imitation::Demonstrations {
    use imitate::eval::{Episodes, Transition};
    let mut eps = Episodes::default();
    let ep: Vec<Transition> = (0..n)
        .map(|t| {
            let x = t as f32 / n as f32;
            let obs = vec![x - 0.5, 2.0 * x, 0.1 - 0.2 * x, x * x];
            Transition {
                next_obs: obs.clone(),
                obs,
                action: vec![(t % 2) as f32],
                reward: 1.0,
                terminated: false,
                truncated: t + 1 == n,
            }
        })
        .collect();
    eps.returns.push(n as f64);
    eps.lengths.push(n);
    eps.transitions.push(ep);
    imitate::imitation::Demonstrations::from_episodes(
        &eps,
        "CartPole-v1",
        4,
        imitate_envs::Space::Discrete { n: 2 },
        0,
        true,
        None,
    )
}

/// `--norm-stats expert`: the statistics are the demonstrations' alone and stay fixed while
/// the policy's states arrive; the paper's (`replay`) take the policy's in from the first
/// refresh on. Older files read as `replay`, and `expert` without a normalization is refused.
#[test]
fn statistics_from_the_expert_alone_are_fixed_and_the_replays_move() {
    use imitate::imitation::gail::Gail;
    use imitate::imitation::residual_state_norm::{compute_stats, NormMode, NormSource};
    use imitate::trainer::Trainer;
    let demos = made_up_demos(200);
    let config = |source| {
        let mut g = GailConfig::default();
        g.state_norm.mode = NormMode::Zscore;
        g.state_norm.source = source;
        g
    };
    let expert_only =
        compute_stats(&demos.obs, 4, &config(NormSource::Expert).state_norm).expect("stats");
    let mut fixed = Gail::new(
        "CartPole-v1",
        &demos,
        config(NormSource::Expert),
        0,
        100_000,
    )
    .expect("gail");
    let mut moving = Gail::new(
        "CartPole-v1",
        &demos,
        config(NormSource::Replay),
        0,
        100_000,
    )
    .expect("gail");
    for _ in 0..2 {
        fixed.iterate().expect("iterate");
        moving.iterate().expect("iterate");
        assert_eq!(fixed.norm.as_ref(), Some(&expert_only));
        let m = moving.norm.as_ref().expect("stats");
        assert!(
            m.n > expert_only.n && m.center != expert_only.center,
            "{m:?}"
        );
    }

    let mut old = serde_json::to_value(config(NormSource::Replay)).expect("json");
    assert!(
        old["state_norm"].get("source").is_none(),
        "left out as before"
    );
    old["state_norm"]["source"] = "expert".into();
    let back: GailConfig = serde_json::from_value(old).expect("read");
    assert_eq!(back.state_norm.source, NormSource::Expert);
    let mut none = GailConfig::default();
    none.state_norm.source = NormSource::Expert;
    refused(none, &["state_norm.source", "--norm-stats", "--state-norm"]);
}

/// The learner's own running observation normalization and a normalization of the
/// discriminator's input alone go together (as in `imitation`'s tuned HalfCheetah GAIL); giving
/// the learner's inputs a second map is refused.
#[test]
fn a_discriminator_only_normalization_goes_with_the_learners_own() {
    use imitate::imitation::gail::Gail;
    use imitate::imitation::residual_state_norm::{NormInputs, NormMode, NormSource};
    use imitate::trainer::Trainer;
    let demos = made_up_demos(200);
    let mut g = GailConfig::default();
    g.ppo.normalize_obs = true;
    g.state_norm.mode = NormMode::Zscore;
    g.state_norm.residual = false;
    g.state_norm.source = NormSource::Expert;
    g.state_norm.inputs = NormInputs {
        policy: false,
        value: false,
        disc: true,
    };
    let mut gail = Gail::new("CartPole-v1", &demos, g.clone(), 0, 100_000).expect("gail");
    gail.iterate().expect("iterate");
    assert!(gail.norm.is_some(), "the discriminator's statistics");
    g.state_norm.inputs.policy = true;
    refused(g, &["--obs-norm", "--norm-inputs"]);
}
