//! HalfCheetah-v5 and Humanoid-v5 against episodes recorded from Gymnasium 1.4.0 on MuJoCo
//! 3.17.0 (`scripts/record_mujoco_fixture.py` writes `tests/fixtures/mujoco_v5.json`): the
//! recorded state after reset is set, the recorded actions replayed, and every observation,
//! reward, reward term and termination flag compared; plus the environments' contract (bad
//! actions, seeding, the time limit, exact resume from a saved state).
//!
//! Needs the `mujoco` feature and MuJoCo set up: run `scripts/setup_mujoco.sh`, use its
//! exports, then `cargo test -p imitate-envs --features mujoco`.
#![cfg(feature = "mujoco")]

use imitate_envs::mujoco::{HalfCheetah, Humanoid};
use imitate_envs::{make, spec, Action, Env, EnvError, Space};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde_json::Value;

const OBS_TOL: f64 = 1e-6;
const REWARD_TOL: f64 = 1e-5;

fn fixture() -> Value {
    let text = include_str!("fixtures/mujoco_v5.json");
    serde_json::from_str(text).expect("fixture is valid JSON")
}

fn f64s(v: &Value) -> Vec<f64> {
    v.as_array()
        .expect("array")
        .iter()
        .map(|x| x.as_f64().expect("number"))
        .collect()
}

fn max_abs_diff(got: &[f64], want: &[f64]) -> f64 {
    assert_eq!(got.len(), want.len(), "lengths differ");
    got.iter()
        .zip(want)
        .map(|(g, w)| (g - w).abs())
        .fold(0.0, f64::max)
}

/// What the parity test needs from both ports.
trait Port: Env {
    fn start(&mut self, qpos: &[f64], qvel: &[f64]) -> Vec<f32>;
    fn obs64(&self) -> Vec<f64>;
    fn state(&self) -> (Vec<f64>, Vec<f64>);
}

impl Port for HalfCheetah {
    fn start(&mut self, qpos: &[f64], qvel: &[f64]) -> Vec<f32> {
        self.set_state(qpos, qvel).unwrap()
    }
    fn obs64(&self) -> Vec<f64> {
        self.observation_f64()
    }
    fn state(&self) -> (Vec<f64>, Vec<f64>) {
        self.qpos_qvel()
    }
}

impl Port for Humanoid {
    fn start(&mut self, qpos: &[f64], qvel: &[f64]) -> Vec<f32> {
        self.set_state(qpos, qvel).unwrap()
    }
    fn obs64(&self) -> Vec<f64> {
        self.observation_f64()
    }
    fn state(&self) -> (Vec<f64>, Vec<f64>) {
        self.qpos_qvel()
    }
}

#[derive(Default, Debug)]
struct Errors {
    obs: f64,
    state: f64,
    reward: f64,
    terms: f64,
}

fn replay(env: &mut dyn Port, ep: &Value) -> Errors {
    let id = ep["id"].as_str().unwrap();
    let mut err = Errors::default();
    let obs = env.start(&f64s(&ep["qpos0"]), &f64s(&ep["qvel0"]));
    let obs0 = f64s(&ep["obs0"]);
    err.obs = max_abs_diff(&env.obs64(), &obs0);
    assert_eq!(obs, obs0.iter().map(|&x| x as f32).collect::<Vec<_>>());
    let steps = ep["steps"].as_array().unwrap();
    for (t, s) in steps.iter().enumerate() {
        let action: Vec<f32> = f64s(&s["action"]).iter().map(|&x| x as f32).collect();
        let step = env.step(Action::Continuous(&action)).unwrap();
        let want = f64s(&s["obs"]);
        let obs64 = env.obs64();
        let e = max_abs_diff(&obs64, &want);
        assert!(e <= OBS_TOL, "{id} step {t}: observation off by {e}");
        assert_eq!(
            step.obs,
            obs64.iter().map(|&x| x as f32).collect::<Vec<_>>(),
            "{id} step {t}: obs is not the float32 cast of observation_f64"
        );
        err.obs = err.obs.max(e);
        let (qpos, qvel) = env.state();
        err.state = err
            .state
            .max(max_abs_diff(&qpos, &f64s(&s["qpos"])))
            .max(max_abs_diff(&qvel, &f64s(&s["qvel"])));
        let e = (step.reward - s["reward"].as_f64().unwrap()).abs();
        assert!(e <= REWARD_TOL, "{id} step {t}: reward off by {e}");
        err.reward = err.reward.max(e);
        let terms = env.reward_terms();
        let mut total = 0.0;
        for (name, want) in s["terms"].as_object().unwrap() {
            let got = terms
                .iter()
                .find(|(n, _)| n == name)
                .unwrap_or_else(|| panic!("{id}: no reward term {name}"))
                .1;
            let e = (got - want.as_f64().unwrap()).abs();
            assert!(e <= REWARD_TOL, "{id} step {t}: {name} off by {e}");
            err.terms = err.terms.max(e);
            total += got;
        }
        assert!((total - step.reward).abs() < 1e-9, "{id}: terms add up");
        assert_eq!(
            step.terminated,
            s["terminated"].as_bool().unwrap(),
            "{id} step {t}"
        );
        assert_eq!(
            step.truncated,
            s["truncated"].as_bool().unwrap(),
            "{id} step {t}"
        );
    }
    err
}

#[test]
fn replays_the_recorded_episodes() {
    let fx = fixture();
    assert_eq!(fx["gymnasium"], "1.4.0");
    assert_eq!(fx["mujoco"], "3.17.0");
    let mut humanoid_fell = false;
    for ep in fx["episodes"].as_array().unwrap() {
        let id = ep["id"].as_str().unwrap();
        let err = match id {
            "HalfCheetah-v5" => replay(&mut HalfCheetah::new().unwrap(), ep),
            "Humanoid-v5" => {
                let last = ep["steps"].as_array().unwrap().last().unwrap();
                humanoid_fell |= last["terminated"].as_bool().unwrap();
                replay(&mut Humanoid::new().unwrap(), ep)
            }
            other => panic!("unexpected id {other}"),
        };
        println!(
            "{id}: {} steps, max |obs - gymnasium| = {:e}, qpos/qvel {:e}, reward {:e}, \
             reward terms {:e}",
            ep["steps"].as_array().unwrap().len(),
            err.obs,
            err.state,
            err.reward,
            err.terms
        );
    }
    assert!(
        humanoid_fell,
        "the fixture has a Humanoid episode that falls"
    );
}

fn random_action(space: &Space, rng: &mut ChaCha8Rng) -> Vec<f32> {
    let Space::Box { low, high } = space else {
        panic!("Box action space")
    };
    low.iter()
        .zip(high)
        .map(|(&l, &h)| rng.random_range(l..=h))
        .collect()
}

#[test]
fn spaces_match_gymnasium() {
    let cheetah = HalfCheetah::new().unwrap();
    assert_eq!(cheetah.observation_space().flat_dim(), 17);
    assert_eq!(
        cheetah.action_space(),
        &Space::Box {
            low: vec![-1.0; 6],
            high: vec![1.0; 6]
        }
    );
    let humanoid = Humanoid::new().unwrap();
    assert_eq!(humanoid.observation_space().flat_dim(), 348);
    assert_eq!(
        humanoid.action_space(),
        &Space::Box {
            low: vec![-0.4; 17],
            high: vec![0.4; 17]
        }
    );
    for id in ["HalfCheetah-v5", "Humanoid-v5"] {
        assert_eq!(spec(id).unwrap().max_episode_steps, 1000);
        assert!(imitate_envs::registered_ids().contains(&id));
    }
}

#[test]
fn bad_actions_are_errors_and_change_nothing() {
    for id in ["HalfCheetah-v5", "Humanoid-v5"] {
        let mut env = make(id).unwrap();
        let n = env.action_space().flat_dim();
        assert!(matches!(
            env.step(Action::Continuous(&vec![0.0; n])),
            Err(EnvError::NotReset)
        ));
        env.reset(Some(3));
        let before = env.save_state();
        let Space::Box { high, .. } = env.action_space().clone() else {
            unreachable!()
        };
        let mut over = vec![0.0; n];
        over[0] = high[0] * 1.01;
        let mut nan = vec![0.0; n];
        nan[n - 1] = f32::NAN;
        for bad in [over, nan, vec![0.0; n - 1], vec![0.0; n + 1]] {
            let r = env.step(Action::Continuous(&bad));
            assert!(
                matches!(r, Err(EnvError::InvalidAction(_))),
                "{id}: {bad:?}"
            );
        }
        assert!(env.step(Action::Discrete(0)).is_err());
        assert_eq!(
            env.save_state(),
            before,
            "{id}: a refused action changed the state"
        );
        // The bounds themselves are in the space.
        env.step(Action::Continuous(&high)).unwrap();
    }
}

#[test]
fn seeding_and_exact_resume() {
    for id in ["HalfCheetah-v5", "Humanoid-v5"] {
        let mut a = make(id).unwrap();
        let mut b = make(id).unwrap();
        assert_eq!(a.reset(Some(7)), b.reset(Some(7)));
        assert_ne!(
            a.reset(Some(7)),
            a.reset(None),
            "{id}: reset(None) draws anew"
        );
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        a.reset(Some(11));
        for _ in 0..10 {
            let act = random_action(a.action_space(), &mut rng);
            a.step(Action::Continuous(&act)).unwrap();
        }
        let saved = a.save_state();
        let acts: Vec<Vec<f32>> = (0..15)
            .map(|_| random_action(a.action_space(), &mut rng))
            .collect();
        let run = |env: &mut Box<dyn Env>| {
            let steps: Vec<_> = acts
                .iter()
                .map(|act| {
                    let s = env.step(Action::Continuous(act)).unwrap();
                    (s, env.reward_terms())
                })
                .collect();
            (steps, env.reset(None))
        };
        let first = run(&mut a);
        b.load_state(&saved).unwrap();
        let second = run(&mut b);
        assert_eq!(first, second, "{id}: resuming from save_state is not exact");
        assert!(b.load_state(&serde_json::json!({"elapsed": 0})).is_err());
    }
    let cheetah = make("HalfCheetah-v5").unwrap().save_state();
    assert!(make("Humanoid-v5").unwrap().load_state(&cheetah).is_err());
}

#[test]
fn half_cheetah_truncates_at_1000_steps() {
    let mut env = make("HalfCheetah-v5").unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    env.reset(Some(5));
    for t in 1..=1000 {
        let act = random_action(env.action_space(), &mut rng);
        let s = env.step(Action::Continuous(&act)).unwrap();
        assert!(!s.terminated);
        assert_eq!(s.truncated, t == 1000, "step {t}");
        assert!(s.obs.iter().all(|x| x.is_finite()));
    }
}

#[test]
fn humanoid_falls_under_random_actions() {
    let mut env = make("Humanoid-v5").unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    env.reset(Some(9));
    let mut fell = None;
    for t in 1..=1000 {
        let act = random_action(env.action_space(), &mut rng);
        let s = env.step(Action::Continuous(&act)).unwrap();
        if s.terminated {
            let terms = env.reward_terms();
            assert_eq!(terms[0], ("reward_survive", 0.0));
            fell = Some(t);
            break;
        }
    }
    assert!(fell.is_some_and(|t| t < 200), "fell at {fell:?}");
}
