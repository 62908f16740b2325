//! CartPole-v1 against trajectories recorded from Gymnasium 1.4.0
//! (`scripts/record_cartpole_fixture.py` writes `tests/fixtures/cartpole_v1.json`).

use imitate_envs::classic_control::CartPole;
use imitate_envs::{make, Action, Env, TimeLimit};
use serde_json::Value;

fn fixture() -> Value {
    let text = include_str!("fixtures/cartpole_v1.json");
    serde_json::from_str(text).expect("fixture is valid JSON")
}

fn f64s(v: &Value) -> Vec<f64> {
    v.as_array()
        .expect("array")
        .iter()
        .map(|x| x.as_f64().expect("number"))
        .collect()
}

#[test]
fn replays_every_recorded_episode_bit_for_bit() {
    let fx = fixture();
    assert_eq!(fx["gymnasium_version"], "1.4.0");
    let episodes = fx["episodes"].as_array().expect("episodes");
    assert!(episodes.len() >= 4);
    let mut saw_truncation = false;
    let mut saw_termination = false;
    for ep in episodes {
        let mut env = TimeLimit::new(CartPole::new(), 500);
        env.reset(Some(0));
        let init = f64s(&ep["initial_state"]);
        let obs0 = env
            .inner_mut()
            .set_state([init[0], init[1], init[2], init[3]]);
        let want0: Vec<f32> = f64s(&ep["initial_obs"]).iter().map(|&x| x as f32).collect();
        assert_eq!(obs0, want0);
        let steps = ep["steps"].as_array().expect("steps");
        for (t, st) in steps.iter().enumerate() {
            let a = st["action"].as_u64().expect("action") as usize;
            let step = env.step(Action::Discrete(a)).expect("valid action");
            let want_obs: Vec<f32> = f64s(&st["obs"]).iter().map(|&x| x as f32).collect();
            assert_eq!(step.obs, want_obs, "seed {} step {t}: obs", ep["seed"]);
            let state = env.inner().state().expect("state");
            assert_eq!(
                state.to_vec(),
                f64s(&st["state"]),
                "seed {} step {t}: state",
                ep["seed"]
            );
            assert_eq!(step.reward, st["reward"].as_f64().expect("reward"));
            assert_eq!(
                step.terminated,
                st["terminated"].as_bool().expect("terminated")
            );
            assert_eq!(
                step.truncated,
                st["truncated"].as_bool().expect("truncated")
            );
            if t + 1 == steps.len() {
                assert!(
                    step.terminated || step.truncated,
                    "episode must end at the recorded step"
                );
                saw_truncation |= step.truncated;
                saw_termination |= step.terminated;
            } else {
                assert!(!step.terminated && !step.truncated, "ended early at {t}");
            }
        }
    }
    assert!(saw_truncation && saw_termination);
}

#[test]
fn registry_gives_time_limit_of_500_and_rejects_unknown_ids() {
    let env = make("CartPole-v1").expect("registered");
    assert_eq!(env.max_episode_steps(), Some(500));
    let err = make("CartPole-v9")
        .err()
        .expect("unknown id is an error")
        .to_string();
    assert!(
        err.contains("CartPole-v9") && err.contains("CartPole-v1"),
        "{err}"
    );
}

#[test]
fn invalid_actions_are_errors_not_clamped() {
    let mut env = make("CartPole-v1").expect("registered");
    assert!(env.step(Action::Discrete(0)).is_err(), "step before reset");
    env.reset(Some(3));
    assert!(env.step(Action::Discrete(2)).is_err());
    assert!(env.step(Action::Continuous(&[0.5])).is_err());
    assert!(env.step(Action::Discrete(1)).is_ok());
}

#[test]
fn same_seed_same_episodes_and_reset_within_bounds() {
    let mut a = make("CartPole-v1").expect("registered");
    let mut b = make("CartPole-v1").expect("registered");
    let oa = a.reset(Some(42));
    assert_eq!(oa, b.reset(Some(42)));
    assert!(oa.iter().all(|x| x.abs() <= 0.05));
    // Unseeded resets continue the generator, identically for identical histories.
    for _ in 0..20 {
        let (ra, rb) = (a.reset(None), b.reset(None));
        assert_eq!(ra, rb);
        assert!(ra.iter().all(|x| x.abs() <= 0.05));
    }
    assert_ne!(a.reset(Some(43)), b.reset(Some(42)));
}

#[test]
fn save_and_load_state_resume_exactly() {
    let mut a = make("CartPole-v1").expect("registered");
    a.reset(Some(5));
    for t in 0..7 {
        a.step(Action::Discrete(t % 2)).expect("step");
    }
    let saved = a.save_state();
    let mut b = make("CartPole-v1").expect("registered");
    b.load_state(&saved).expect("load");
    for t in 0..600 {
        let act = Action::Discrete((t * 7 / 3) % 2);
        let (sa, sb) = (a.step(act).expect("a"), b.step(act).expect("b"));
        assert_eq!(sa, sb);
        if sa.terminated || sa.truncated {
            assert_eq!(a.reset(None), b.reset(None));
        }
    }
    assert!(b.load_state(&serde_json::json!({"elapsed": 1})).is_err());
}
