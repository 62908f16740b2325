//! LunarLander-v3 (discrete and continuous) against episodes recorded from Gymnasium 1.4.0
//! (`scripts/record_lunar_fixture.py` writes `tests/fixtures/lunar_lander_v3.json`), replayed with
//! Gymnasium's recorded random draws; plus the environment's contract (bad actions, seeding, the
//! time limit, state saving).

use imitate_envs::box2d::{LunarLander, RandomSource};
use imitate_envs::{make, spec, Action, Env, Step, TimeLimit, VecActions, VecEnv};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde_json::Value;
use std::collections::{BTreeSet, VecDeque};

const OBS_TOL: f64 = 1e-3;
const REWARD_TOL: f64 = 1e-3;

fn fixture() -> Value {
    let text = include_str!("fixtures/lunar_lander_v3.json");
    serde_json::from_str(text).expect("fixture is valid JSON")
}

fn f64s(v: &Value) -> Vec<f64> {
    v.as_array()
        .expect("array")
        .iter()
        .map(|x| x.as_f64().expect("number"))
        .collect()
}

fn max_err(got: &[f32], want: &[f64]) -> f64 {
    assert_eq!(got.len(), want.len());
    got.iter()
        .zip(want)
        // The fixture holds float32 values (shortest repr): compare float32 with float32.
        .map(|(&g, &w)| (f64::from(g) - f64::from(w as f32)).abs())
        .fold(0.0, f64::max)
}

#[test]
fn replays_every_recorded_episode() {
    let fx = fixture();
    assert_eq!(fx["gymnasium_version"], "1.4.0");
    let episodes = fx["episodes"].as_array().expect("episodes");
    let (mut n_discrete, mut n_continuous) = (0, 0);
    let mut ends = BTreeSet::new();
    let (mut worst_obs, mut worst_reward) = (0.0f64, 0.0f64);
    for ep in episodes {
        let id = ep["id"].as_str().expect("id");
        let continuous = match id {
            "LunarLander-v3" => false,
            "LunarLanderContinuous-v3" => true,
            other => panic!("unexpected id {other}"),
        };
        if continuous {
            n_continuous += 1;
        } else {
            n_discrete += 1;
        }
        let seed = ep["seed"].as_u64().expect("seed");
        let draws: VecDeque<f64> = f64s(&ep["draws"]).into();
        let mut env = TimeLimit::new(LunarLander::new(continuous), 1000);
        assert_eq!(env.id(), id);
        env.inner_mut()
            .set_random_source(RandomSource::Recorded(draws));
        let obs0 = env.reset(Some(seed));
        let (mut ep_obs, mut ep_reward) = (max_err(&obs0, &f64s(&ep["initial_obs"])), 0.0f64);
        let steps = ep["steps"].as_array().expect("steps");
        for (t, st) in steps.iter().enumerate() {
            let step = if continuous {
                let a: Vec<f32> = f64s(&st["action"]).iter().map(|&x| x as f32).collect();
                env.step(Action::Continuous(&a))
            } else {
                env.step(Action::Discrete(
                    st["action"].as_u64().expect("action") as usize
                ))
            }
            .expect("valid action");
            let e = max_err(&step.obs, &f64s(&st["obs"]));
            ep_obs = ep_obs.max(e);
            let r = (step.reward - st["reward"].as_f64().expect("reward")).abs();
            // LUNAR_DEBUG=1 prints every step that is not bit-exact.
            if std::env::var("LUNAR_DEBUG").is_ok() && (e > 0.0 || r > 0.0) {
                eprintln!("{id} seed {seed} step {t}: obs err {e:e} reward err {r:e}\n got {:?}\nwant {}\n reward {} want {}", step.obs, st["obs"], step.reward, st["reward"]);
            }
            ep_reward = ep_reward.max(r);
            assert!(
                e <= OBS_TOL && r <= REWARD_TOL,
                "{id} seed {seed} step {t}: obs error {e:e}, reward error {r:e}\n got {:?}\nwant {}",
                step.obs,
                st["obs"]
            );
            let want_term = st["terminated"].as_bool().expect("terminated");
            let want_trunc = st["truncated"].as_bool().expect("truncated");
            assert_eq!(
                (step.terminated, step.truncated),
                (want_term, want_trunc),
                "{id} seed {seed} step {t}: (terminated, truncated)"
            );
            if t + 1 < steps.len() {
                assert!(!want_term && !want_trunc, "fixture ends early at {t}");
            } else {
                assert!(
                    want_term || want_trunc,
                    "the last recorded step ends the episode"
                );
            }
        }
        match env.inner().random_source() {
            RandomSource::Recorded(left) => assert!(
                left.is_empty(),
                "{id} seed {seed}: {} recorded draws were not used",
                left.len()
            ),
            RandomSource::Rng(_) => panic!("the recorded source was replaced"),
        }
        eprintln!(
            "{id} seed {seed} ({} steps, {}): max |obs error| {ep_obs:e}, max |reward error| {ep_reward:e}",
            steps.len(),
            ep["end"].as_str().unwrap_or("?")
        );
        worst_obs = worst_obs.max(ep_obs);
        worst_reward = worst_reward.max(ep_reward);
        ends.insert((continuous, ep["end"].as_str().expect("end").to_string()));
    }
    eprintln!("all episodes: max |obs error| {worst_obs:e}, max |reward error| {worst_reward:e}");
    assert!(n_discrete >= 5 && n_continuous >= 2);
    for need in [
        (false, "crash"),
        (false, "rest"),
        (false, "time_limit"),
        (true, "rest"),
        (true, "out_of_bounds"),
    ] {
        assert!(
            ends.contains(&(need.0, need.1.to_string())),
            "no episode ends as {need:?}"
        );
    }
}

#[test]
fn registry_specs_and_spaces() {
    for (id, continuous) in [
        ("LunarLander-v3", false),
        ("LunarLanderContinuous-v3", true),
    ] {
        let s = spec(id).expect("registered");
        assert_eq!(s.max_episode_steps, 1000);
        assert_eq!(s.reward_threshold, Some(200.0));
        let env = make(id).expect("registered");
        assert_eq!(env.id(), id);
        assert_eq!(env.max_episode_steps(), Some(1000));
        assert_eq!(env.observation_space().flat_dim(), 8);
        if continuous {
            assert_eq!(env.action_space().discrete_n(), None);
            assert_eq!(env.action_space().flat_dim(), 2);
        } else {
            assert_eq!(env.action_space().discrete_n(), Some(4));
        }
    }
}

#[test]
fn invalid_actions_are_errors_not_clamped() {
    let mut env = make("LunarLander-v3").expect("registered");
    assert!(env.step(Action::Discrete(0)).is_err(), "step before reset");
    env.reset(Some(3));
    assert!(env.step(Action::Discrete(4)).is_err());
    assert!(env.step(Action::Discrete(usize::MAX)).is_err());
    assert!(env.step(Action::Continuous(&[0.5, 0.0])).is_err());
    for a in 0..4 {
        assert!(env.step(Action::Discrete(a)).is_ok());
    }

    let mut env = make("LunarLanderContinuous-v3").expect("registered");
    assert!(
        env.step(Action::Continuous(&[0.0, 0.0])).is_err(),
        "step before reset"
    );
    env.reset(Some(3));
    for bad in [
        &[f32::NAN, 0.0][..],
        &[0.0, f32::NAN],
        &[f32::INFINITY, 0.0],
        &[1.5, 0.0],
        &[0.0, -1.01],
        &[0.0],
        &[0.0, 0.0, 0.0],
    ] {
        assert!(
            env.step(Action::Continuous(bad)).is_err(),
            "{bad:?} must be rejected"
        );
    }
    assert!(env.step(Action::Discrete(0)).is_err());
    assert!(env.step(Action::Continuous(&[1.0, -1.0])).is_ok());
    assert!(env.step(Action::Continuous(&[-1.0, 0.7])).is_ok());
}

fn random_action<'a>(continuous: bool, rng: &mut ChaCha8Rng, buf: &'a mut [f32; 2]) -> Action<'a> {
    if continuous {
        buf[0] = rng.random_range(-1.0..=1.0);
        buf[1] = rng.random_range(-1.0..=1.0);
        Action::Continuous(&buf[..])
    } else {
        Action::Discrete(rng.random_range(0..4))
    }
}

fn run_episode(env: &mut dyn Env, seed: Option<u64>, rng: &mut ChaCha8Rng) -> Vec<Step> {
    let continuous = env.action_space().discrete_n().is_none();
    let first = env.reset(seed);
    let mut steps = vec![Step {
        obs: first,
        reward: 0.0,
        terminated: false,
        truncated: false,
    }];
    let mut buf = [0.0f32; 2];
    loop {
        let step = env
            .step(random_action(continuous, rng, &mut buf))
            .expect("valid action");
        let done = step.terminated || step.truncated;
        steps.push(step);
        if done {
            return steps;
        }
    }
}

#[test]
fn same_seed_same_episodes_under_random_actions() {
    for id in ["LunarLander-v3", "LunarLanderContinuous-v3"] {
        let mut a = make(id).expect("registered");
        let mut b = make(id).expect("registered");
        let (mut ra, mut rb) = (ChaCha8Rng::seed_from_u64(9), ChaCha8Rng::seed_from_u64(9));
        let ea = run_episode(a.as_mut(), Some(42), &mut ra);
        let eb = run_episode(b.as_mut(), Some(42), &mut rb);
        assert!(
            ea.len() > 10,
            "{id}: a random episode lasts more than 10 steps"
        );
        assert_eq!(ea, eb, "{id}: same seed, same actions, same episode");
        // Unseeded resets continue the generator identically.
        for _ in 0..3 {
            assert_eq!(
                run_episode(a.as_mut(), None, &mut ra),
                run_episode(b.as_mut(), None, &mut rb)
            );
        }
        // Reseeding restarts the same episode; another seed gives another one.
        let mut rc = ChaCha8Rng::seed_from_u64(9);
        assert_eq!(run_episode(a.as_mut(), Some(42), &mut rc), ea);
        assert_ne!(a.reset(Some(43)), b.reset(Some(42)));
        // Observations start near the top centre, legs in the air.
        let o = b.reset(Some(7));
        assert!(o[0].abs() < 0.1 && (o[1] - 1.4).abs() < 0.1, "{o:?}");
        assert_eq!(&o[6..], &[0.0, 0.0]);
    }
}

/// Gymnasium's `heuristic()` with a fixed altitude target (as the fixture's hovering episode):
/// never lands.
fn hover(s: &[f32]) -> usize {
    let s: Vec<f64> = s.iter().map(|&x| f64::from(x)).collect();
    let angle_targ = (s[0] * 0.5 + s[2]).clamp(-0.4, 0.4);
    let angle_todo = (angle_targ - s[4]) * 0.5 - s[5];
    let hover_todo = (0.5 - s[1]) * 0.5 - s[3] * 0.5;
    if hover_todo > angle_todo.abs() && hover_todo > 0.05 {
        2
    } else if angle_todo < -0.05 {
        3
    } else if angle_todo > 0.05 {
        1
    } else {
        0
    }
}

#[test]
fn episodes_end_by_step_1000() {
    let mut env = make("LunarLander-v3").expect("registered");
    let mut obs = env.reset(Some(0));
    let mut t = 0;
    loop {
        let step = env.step(Action::Discrete(hover(&obs))).expect("step");
        t += 1;
        obs = step.obs;
        assert!(!step.terminated, "the hovering lander terminated at {t}");
        if step.truncated {
            break;
        }
        assert!(t < 1000);
    }
    assert_eq!(t, 1000, "truncated exactly at the time limit");

    let mut rng = ChaCha8Rng::seed_from_u64(1);
    for id in ["LunarLander-v3", "LunarLanderContinuous-v3"] {
        let mut env = make(id).expect("registered");
        for k in 0..10 {
            let ep = run_episode(env.as_mut(), Some(k), &mut rng);
            let last = ep.last().expect("steps");
            assert!(ep.len() - 1 <= 1000);
            assert!(last.terminated || last.truncated);
            if last.terminated && !last.truncated {
                assert!(last.reward == -100.0 || last.reward == 100.0);
            }
        }
    }
}

/// A snapshot is the running episode's record, and loading it replays it: from a saved state in
/// the middle of an episode (the ground touched, engines fired) a fresh environment goes on
/// exactly as the original, bit for bit, through the time limit's counter and the next reset.
#[test]
fn a_saved_state_is_replayed_exactly() {
    for id in ["LunarLander-v3", "LunarLanderContinuous-v3"] {
        let mut env = make(id).expect("registered");
        let continuous = env.action_space().discrete_n().is_none();
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let mut buf = [0.0f32; 2];
        env.reset(Some(3));
        for _ in 0..60 {
            env.step(random_action(continuous, &mut rng, &mut buf))
                .expect("step");
        }
        let saved = env.save_state();
        assert!(!saved.is_null(), "{id}");
        let mut copy = make(id).expect("registered");
        copy.load_state(&saved).expect("load");
        assert_eq!(copy.save_state(), saved, "{id}");
        let mut episodes = 0;
        for _ in 0..600 {
            let a = random_action(continuous, &mut rng, &mut buf);
            let (x, y) = (env.step(a).expect("a"), copy.step(a).expect("b"));
            assert_eq!(
                (&x.obs, x.reward, x.terminated),
                (&y.obs, y.reward, y.terminated)
            );
            assert_eq!(x.truncated, y.truncated, "{id}");
            if x.terminated || x.truncated {
                episodes += 1;
                assert_eq!(
                    env.reset(None),
                    copy.reset(None),
                    "{id}: the generator goes on"
                );
            }
        }
        assert!(episodes > 0, "{id}: an episode ended and reset");
    }
}

/// Bad saved states are refused, naming the environment; with draws recorded from Gymnasium
/// there is no generator to save.
#[test]
fn bad_or_missing_states_are_refused() {
    let mut env = LunarLander::discrete();
    assert_eq!(env.save_state(), Value::Null, "before the first reset");
    let err = env.load_state(&Value::Null).expect_err("null").to_string();
    assert!(
        err.contains("LunarLander-v3") && err.contains("no saved episode"),
        "{err}"
    );
    env.reset(Some(1));
    env.step(Action::Discrete(2)).expect("step");
    let mut saved = env.save_state();
    saved["controls"][0] = serde_json::json!({"Continuous": [0.5, 0.5]});
    let err = env
        .load_state(&saved)
        .expect_err("foreign control")
        .to_string();
    assert!(err.contains("not an action of this version"), "{err}");
    let err = env
        .load_state(&serde_json::json!({"start": 1}))
        .expect_err("garbage")
        .to_string();
    assert!(err.contains("LunarLander-v3"), "{err}");
    env.set_random_source(RandomSource::Recorded((0..40).map(|_| 0.0).collect()));
    env.reset(None);
    assert_eq!(env.save_state(), Value::Null, "recorded draws");
}

/// A vector of LunarLanders saves and restores exactly (episodes running, some auto-reset).
#[test]
fn runs_in_a_vector_env_which_restores_it_exactly() {
    let make_vec = || VecEnv::new(4, || make("LunarLanderContinuous-v3")).expect("vector env");
    let mut venv = make_vec();
    venv.reset(0);
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let mut actions = || -> Vec<f32> { (0..8).map(|_| rng.random_range(-1.0..=1.0)).collect() };
    let mut finished = 0;
    for _ in 0..400 {
        venv.step(VecActions::Continuous(&actions())).expect("step");
        finished += venv.finished().len();
    }
    assert!(finished > 0, "random episodes end and auto-reset");
    let saved = venv.save_state();
    let mut copy = make_vec();
    assert!(copy.load_state(&saved, 99).expect("restore"), "exact");
    for _ in 0..200 {
        let a = actions();
        venv.step(VecActions::Continuous(&a)).expect("a");
        copy.step(VecActions::Continuous(&a)).expect("b");
        assert_eq!(venv.obs(), copy.obs());
        assert_eq!(venv.rewards(), copy.rewards());
    }
}

/// Environments that cannot snapshot (LunarLanders on recorded draws, here all zeros) make the
/// vector fall back to fresh episodes, and say it was not exact.
#[test]
fn a_vector_env_without_snapshots_falls_back_to_fresh_episodes() {
    let make_vec = || {
        VecEnv::new(2, || {
            let mut l = LunarLander::continuous();
            l.set_random_source(RandomSource::Recorded((0..10_000).map(|_| 0.0).collect()));
            Ok(Box::new(l) as Box<dyn Env>)
        })
        .expect("vector env")
    };
    let mut venv = make_vec();
    venv.reset(0);
    for _ in 0..30 {
        venv.step(VecActions::Continuous(&[1.0, 0.5, 1.0, -0.5]))
            .expect("step");
    }
    let saved = venv.save_state();
    let exact = venv.load_state(&saved, 99).expect("fallback restore");
    assert!(!exact);
    assert_eq!(venv.obs(), make_vec().reset(99), "fresh episodes");
}

#[test]
fn exhausted_recorded_draws_are_an_error() {
    let mut env = LunarLander::discrete();
    // 12 heights + 2 force + 2 for the reset's step, then one more step's worth.
    let draws: VecDeque<f64> = (0..18).map(|i| if i < 12 { 3.0 } else { 0.0 }).collect();
    env.set_random_source(RandomSource::Recorded(draws));
    env.reset(None);
    assert!(env.step(Action::Discrete(0)).is_ok());
    let err = env.step(Action::Discrete(0)).expect_err("out of draws");
    assert!(err.to_string().contains("exhausted"), "{err}");
}

/// Raw throughput, single thread (the test profile is optimised):
/// `cargo test -p imitate-envs --test lunar_lander_parity -- --ignored --nocapture bench`.
#[test]
#[ignore]
fn bench_steps_per_second() {
    for id in ["LunarLander-v3", "LunarLanderContinuous-v3"] {
        let mut env = make(id).expect("registered");
        let continuous = env.action_space().discrete_n().is_none();
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        let mut buf = [0.0f32; 2];
        env.reset(Some(0));
        let n = 200_000;
        let (mut episodes, start) = (0, std::time::Instant::now());
        for _ in 0..n {
            let step = env
                .step(random_action(continuous, &mut rng, &mut buf))
                .expect("step");
            if step.terminated || step.truncated {
                env.reset(None);
                episodes += 1;
            }
        }
        let secs = start.elapsed().as_secs_f64();
        println!(
            "{id}: {n} random-action steps ({episodes} episodes, resets included) in {secs:.2} s = {:.0} steps/s",
            n as f64 / secs
        );
    }
}
