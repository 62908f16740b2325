//! The tuned-GAIL options of `config.json` (`gail.grad_penalty`, `gail.grad_penalty_target`,
//! `gail.absorbing`): what older files read as, and every bad value or combination refused,
//! naming the field and its flag.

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
