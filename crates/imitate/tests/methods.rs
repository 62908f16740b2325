//! The method registry: every name parses back, each method's configuration is what its name
//! says, and bad names are refused with the known ones listed.

use imitate::imitation::discriminator::DiscKind;
use imitate::imitation::gail::{GailConfig, DEFAULT_HISTORY};
use imitate::imitation::residual_state_norm::{NormMode, StateNormConfig};
use imitate::imitation::Method;
use imitate::rl::{PpoConfig, PpoPreset};

fn config(m: Method) -> GailConfig {
    m.gail_config(PpoConfig::default()).expect("adversarial")
}

#[test]
fn names_are_unique_and_parse_back() {
    let names: Vec<&str> = Method::ALL.iter().map(|m| m.name()).collect();
    assert_eq!(
        names,
        [
            "bc",
            "gail",
            "gail-1",
            "gail-2",
            "gail-norm",
            "gail-norm-robust",
            "gail-obsnorm",
            "airl",
            "dagger",
            "dac",
            "sqil"
        ]
    );
    for m in Method::ALL {
        assert_eq!(Method::from_name(m.name()), Some(m));
        assert_eq!(m.name().parse::<Method>().expect("parses"), m);
        assert_eq!(m.to_string(), m.name());
        let json = serde_json::to_string(&m).expect("serializes");
        assert_eq!(json, format!("\"{}\"", m.name()));
        assert_eq!(serde_json::from_str::<Method>(&json).expect("reads"), m);
        assert!(!m.summary().is_empty());
    }
}

#[test]
fn unknown_names_are_refused_with_the_known_ones() {
    let err = "gail_norm".parse::<Method>().expect_err("underscore");
    assert!(err.to_string().contains("gail-norm-robust"), "{err}");
    assert!(serde_json::from_str::<Method>("\"GailNorm\"").is_err());
    assert!(serde_json::from_str::<Method>("3").is_err());
    assert_eq!(Method::from_name(""), None);
}

#[test]
fn only_bc_has_a_bc_configuration() {
    assert!(Method::Bc.bc_config().is_some());
    assert!(Method::Bc.gail_config(PpoConfig::default()).is_none());
    assert!(!Method::Bc.is_adversarial());
    assert!(!Method::Dagger.is_adversarial());
    assert!(Method::Dagger.bc_config().is_none());
    assert!(Method::Dagger.gail_config(PpoConfig::default()).is_none());
    assert!(Method::Dagger.dagger_config().is_some());
    let adversarial = Method::ALL.iter().filter(|m| m.is_adversarial()).count();
    assert_eq!(
        adversarial,
        Method::ALL.len() - 4,
        "all but bc, dagger, dac and sqil"
    );
    for m in [Method::Dac, Method::Sqil] {
        assert!(m.is_off_policy() && !m.is_adversarial(), "{m}");
        assert!(m.gail_config(PpoConfig::default()).is_none(), "{m}");
        assert!(
            m.bc_config().is_none() && m.dagger_config().is_none(),
            "{m}"
        );
    }
    assert!(Method::Dac.dac_config().is_some() && Method::Dac.sqil_config().is_none());
    assert!(Method::Sqil.sqil_config().is_some() && Method::Sqil.dac_config().is_none());
    assert!(Method::Dac.learns_reward() && !Method::Sqil.learns_reward());
    let off = Method::ALL.iter().filter(|m| m.is_off_policy()).count();
    assert_eq!(off, 2);
    for m in Method::ALL.iter().filter(|m| m.is_adversarial()) {
        assert!(m.bc_config().is_none(), "{m}");
        assert!(m.is_adversarial(), "{m}");
        config(*m)
            .validate()
            .expect("every registry configuration is valid");
    }
}

#[test]
fn each_configuration_is_what_its_name_says() {
    let plain = GailConfig::default();
    assert_eq!(config(Method::Gail), plain);
    let g1 = config(Method::Gail1);
    assert_eq!(
        (g1.disc, g1.history),
        (DiscKind::Attention, DEFAULT_HISTORY)
    );
    assert_eq!(g1.state_norm, StateNormConfig::default());
    let g2 = config(Method::Gail2);
    assert_eq!((g2.disc, g2.history), (DiscKind::Mlp, 0));
    assert_eq!(g2.state_norm, StateNormConfig::paper());
    let norm = config(Method::GailNorm);
    assert_eq!(
        (norm.disc, norm.history),
        (DiscKind::Attention, DEFAULT_HISTORY)
    );
    assert_eq!(norm.state_norm, StateNormConfig::paper());
    let robust = config(Method::GailNormRobust);
    assert_eq!(robust.state_norm.mode, NormMode::Robust);
    assert_eq!(
        GailConfig {
            state_norm: StateNormConfig::paper(),
            ..robust.clone()
        },
        norm,
        "gail-norm-robust differs from gail-norm in the normalization mode only"
    );
    let airl = config(Method::Airl);
    assert_eq!(
        GailConfig {
            disc: DiscKind::Airl,
            reward: imitate::imitation::adversarial::RewardForm::Logit,
            ..plain.clone()
        },
        airl,
        "airl: GAIL but for its discriminator and the logit reward (AIRL's f - log pi)"
    );
    assert!(airl.airl_state_only, "the state-only reward by default");
    // AIRL refuses the options it does not implement, by name.
    for (bad, field) in [
        (
            GailConfig {
                state_norm: StateNormConfig::paper(),
                ..airl.clone()
            },
            "state_norm",
        ),
        (
            GailConfig {
                grad_penalty: 10.0,
                ..airl.clone()
            },
            "grad_penalty",
        ),
        (
            GailConfig {
                history: 4,
                ..airl.clone()
            },
            "history",
        ),
    ] {
        let err = bad.validate().unwrap_err().to_string();
        assert!(err.contains(field), "{err}");
    }
    // Everything but the methods' own fields is GailConfig's default.
    for m in Method::ALL.iter().filter(|m| m.is_adversarial()) {
        let g = config(*m);
        assert_eq!(
            (
                g.disc_hidden,
                g.disc_lr,
                g.disc_batch_size,
                g.disc_updates,
                g.replay_capacity
            ),
            (
                plain.disc_hidden.clone(),
                plain.disc_lr,
                plain.disc_batch_size,
                plain.disc_updates,
                plain.replay_capacity
            ),
            "{m}"
        );
    }
}

#[test]
fn the_method_decides_the_learners_observation_normalization() {
    // The mujoco preset normalizes observations; only gail-obsnorm keeps that.
    let ppo = PpoPreset::Mujoco.config();
    assert!(ppo.normalize_obs);
    for m in Method::ALL.iter().filter(|m| m.is_adversarial()) {
        let g = m.gail_config(ppo.clone()).expect("adversarial");
        assert_eq!(g.ppo.normalize_obs, *m == Method::GailObsNorm, "{m}");
        assert_eq!(g.ppo.preset, PpoPreset::Mujoco);
        assert_eq!(g.ppo.n_steps, ppo.n_steps);
    }
    let g = Method::GailObsNorm
        .gail_config(PpoConfig::default())
        .expect("adv");
    assert!(g.ppo.normalize_obs);
}

#[test]
fn presets_are_named_and_start_from_their_values() {
    for (p, name) in [
        (PpoPreset::Default, "default"),
        (PpoPreset::Paper, "paper"),
        (PpoPreset::Lunar, "lunar"),
        (PpoPreset::Mujoco, "mujoco"),
        (PpoPreset::Imitation, "imitation"),
    ] {
        assert_eq!(p.name(), name);
        assert_eq!(p.config().preset, p);
        p.config().validate().expect("valid");
        let json = serde_json::to_string(&p).expect("serializes");
        assert_eq!(json, format!("\"{name}\""));
    }
    // Values the presets document (ppo.rs), after their move to struct updates.
    let paper = PpoPreset::Paper.config();
    assert_eq!(
        (paper.n_envs, paper.n_steps, paper.hidden.clone()),
        (1, 500, vec![128])
    );
    assert_eq!(
        (paper.actor_lr, paper.critic_lr, paper.max_grad_norm),
        (1e-3, 1e-2, None)
    );
    let lunar = PpoPreset::Lunar.config();
    assert_eq!(
        (lunar.n_envs, lunar.gamma, lunar.ent_coef),
        (16, 0.999, 0.01)
    );
    let mujoco = PpoPreset::Mujoco.config();
    assert_eq!(
        (mujoco.n_steps, mujoco.anneal_lr, mujoco.normalize_obs),
        (2048, true, true)
    );
    // imitation 1.0's tuned HalfCheetah learner (its tuned_hps file, README "Tuning GAIL").
    let imitation = PpoPreset::Imitation.config();
    assert_eq!(
        (imitation.n_envs, imitation.n_steps, imitation.batch_size()),
        (8, 512, 4096)
    );
    assert_eq!(
        (
            imitation.n_epochs,
            imitation.minibatch_size,
            imitation.hidden.clone()
        ),
        (5, 64, vec![32, 32])
    );
    assert_eq!(
        (imitation.gamma, imitation.clip_range, imitation.ent_coef),
        (0.95, 0.1, 4e-6)
    );
    assert_eq!(
        (
            imitation.actor_lr,
            imitation.anneal_lr,
            imitation.max_grad_norm
        ),
        (2.625e-4, false, Some(0.8))
    );
    assert!(imitation.normalize_obs);
    assert!(serde_json::from_str::<PpoPreset>("\"fast\"").is_err());
}
