//! Discrete SAC (Christodoulou 2019) on CartPole-v1, and DAC and SQIL on it: the engine policy
//! and the saved actor act alike, a run stopped and resumed equals one straight through (the
//! replay buffer regenerated from action indices), a checkpoint whose indices are not actions is
//! refused, and each learns CartPole within a CartPole-sized budget: SAC on the environment's
//! reward, DAC and SQIL from 50 demonstrations of the committed expert without it.

mod common;
use common::metrics_without_time;
use imitate::divergence::DivergenceGuard;
use imitate::imitation::Method;
use imitate::rl::sac::SacPolicy;
use imitate::rl::{Sac, SacConfig};
use imitate::trainer::Trainer;
use imitate_experiments::pipeline::{self, OutputMode, TrainConfig};
use imitate_experiments::run::{self, RunDir};
use std::path::Path;

const ENV: &str = "CartPole-v1";

/// SAC small enough for CartPole in a test.
fn small() -> SacConfig {
    SacConfig {
        learning_starts: 1_000,
        batch_size: 64,
        hidden: vec![64, 64],
        steps_per_iteration: 500,
        ..SacConfig::default()
    }
}

/// The categorical policy on the engine and the candle actor it exports choose the same
/// actions, greedy and sampled; Q-networks have one output per action.
#[test]
fn the_engine_policy_and_its_saved_actor_agree() {
    let mut sac = Sac::new(ENV, small(), 3).expect("sac");
    for _ in 0..3 {
        sac.iterate().expect("iterate");
    }
    assert_eq!(sac.act_dim(), 1, "an action is its index");
    assert_eq!(sac.q().q1.output(), 2);
    assert_eq!(sac.q().q1.input(), 4);
    let SacPolicy::Categorical(policy) = sac.policy() else {
        panic!("CartPole needs the categorical policy")
    };
    let actor = sac.actor().expect("actor");
    let obs: Vec<f32> = (0..64)
        .map(|i| ((i * 37 % 19) as f32 - 9.0) / 9.0)
        .collect();
    let mut tape = imitate::nn::engine::Tape::new();
    let greedy = policy.act(&obs, None, &mut tape).expect("act");
    assert_eq!(greedy, actor.act(&obs, None).expect("act").0);
    use rand::SeedableRng;
    let (mut r1, mut r2) = (
        rand_chacha::ChaCha8Rng::seed_from_u64(9),
        rand_chacha::ChaCha8Rng::seed_from_u64(9),
    );
    let sampled = policy.act(&obs, Some(&mut r1), &mut tape).expect("act");
    assert_eq!(sampled, actor.act(&obs, Some(&mut r2)).expect("act").0);
    assert!(sampled.iter().all(|&a| a == 0.0 || a == 1.0));
}

/// Stopped after 3 iterations and resumed from the checkpoint in fresh objects: the same
/// metrics and final state as one run straight through; the checkpoint keeps the action
/// indices (one float each) and resuming regenerates every transition from them.
#[test]
fn discrete_sac_stopped_and_resumed_equals_straight_through() {
    let tmp = tempfile::tempdir().expect("tmp");
    let (total, stop) = (4_000, 1_500);
    let train = |sac: &mut Sac, dir: &RunDir, steps: u64, resume: bool| {
        let guard = DivergenceGuard::DEFAULT;
        run::train(sac, dir, steps, 1, resume, &guard, &mut |_| {}).expect("train");
    };
    let mut a = Sac::new(ENV, small(), 7).expect("sac");
    train(
        &mut a,
        &RunDir::open(&tmp.path().join("a"), false, false).expect("a"),
        total,
        false,
    );
    let path = tmp.path().join("b");
    let mut b = Sac::new(ENV, small(), 7).expect("sac");
    train(
        &mut b,
        &RunDir::open(&path, false, false).expect("b"),
        stop,
        false,
    );
    let mut c = Sac::new(ENV, small(), 7).expect("sac");
    train(
        &mut c,
        &RunDir::open(&path, false, true).expect("c"),
        total,
        true,
    );
    assert_eq!(
        metrics_without_time(&tmp.path().join("a")),
        metrics_without_time(&path)
    );
    assert!(a.replay == c.replay, "replay buffers differ");
    let (ta, sa) = a.checkpoint().expect("a").into_parts();
    let (tc, sc) = c.checkpoint().expect("c").into_parts();
    assert_eq!(sa, sc);
    assert_eq!(sa["replay"], "actions");
    assert_eq!(ta["replay/actions"].dims(), &[4_000, 1]);
    for (k, t) in &ta {
        let x = t.flatten_all().unwrap().to_vec1::<f32>().unwrap();
        let y = tc[k].flatten_all().unwrap().to_vec1::<f32>().unwrap();
        assert_eq!(x, y, "{k}");
    }
}

/// A checkpoint whose replay actions are not indices of the space is refused by name, before
/// anything is stepped.
#[test]
fn checkpoint_actions_that_are_not_indices_are_refused() {
    let mut a = Sac::new(ENV, small(), 7).expect("sac");
    for _ in 0..2 {
        a.iterate().expect("iterate");
    }
    let (mut t, state) = a.checkpoint().expect("checkpoint").into_parts();
    let file = Path::new("ckpt.safetensors");
    for bad in [2.0f32, 0.5, -1.0] {
        let mut v = t["replay/actions"]
            .flatten_all()
            .unwrap()
            .to_vec1::<f32>()
            .unwrap();
        v[10] = bad;
        let n = v.len();
        let tensor = candle_core::Tensor::from_vec(v, (n, 1), &candle_core::Device::Cpu).unwrap();
        t.insert("replay/actions".into(), tensor);
        let mut fresh = Sac::new(ENV, small(), 7).expect("sac");
        let err = fresh
            .restore(&imitate::checkpoint::Restore::new(&t, &state, file))
            .expect_err("not an action");
        let msg = err.to_string();
        assert!(
            msg.contains("ckpt.safetensors") && msg.contains("Discrete(2)"),
            "{msg}"
        );
    }
}

/// `method` (SAC on the environment's reward, DAC or SQIL from `demos`) on CartPole-v1 at seed
/// 0 for `steps` with [`small`]'s SAC; returns its greedy mean return over 10 episodes.
fn learn(method: Method, demos: &Path, out: &Path, steps: u64) -> f64 {
    let mut cfg = TrainConfig::for_method(method, ENV, demos.into(), 0, steps, Default::default());
    match (cfg.dac.as_mut(), cfg.sqil.as_mut()) {
        (Some(d), _) => {
            // A minibatch of the SAC's size every second step: a third of DAC's cost here.
            (d.sac, d.disc_batch_size, d.disc_every) = (small(), 64, 2);
        }
        (_, Some(q)) => q.sac = small(),
        _ => unreachable!("an off-policy method"),
    }
    cfg.eval_episodes = 10;
    cfg.checkpoint_every = 0;
    let o = pipeline::train_imitation(cfg, out, OutputMode::default(), &mut |_| {}).expect("run");
    eprintln!(
        "{method}: greedy {:.1} +- {:.1} over {} episodes after {} steps",
        o.eval.mean_return, o.eval.std_return, o.eval.episodes, o.env_steps
    );
    o.eval.mean_return
}

/// DAC and SQIL on discrete SAC imitate CartPole-v1 from 50 demonstrations of the committed
/// expert (500 every episode) without its reward: greedy returns of at least 400 (0.8
/// normalized; random is about 22) within 30k steps.
///
/// Measured before the bar was written, on an AMD EPYC with the native kernels (`imitate train
/// --algo dac|sqil --env CartPole-v1 --demos D --steps 30000 --learning-starts 1000
/// --sac-hidden 64,64 --sac-batch 64 --eval-episodes 10 --seed K`, DAC with `--disc-batch 64
/// --disc-every 2`), greedy means at seeds 0, 1, 2: DAC 489.9, 492.9, 468.3 (with its default
/// discriminator minibatch of 256 every step: 463.2, 497.4, 500.0); SQIL 451.6, 498.5, 495.0.
/// The bar sits below every one; the test runs seed 0.
#[test]
fn dac_and_sqil_on_discrete_sac_imitate_cartpole() {
    let tmp = tempfile::tempdir().expect("tmp");
    let expert = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../experts")
        .join(ENV);
    let demos = tmp.path().join("demos.npz");
    pipeline::record_demos(&expert, 50, 0, false, &demos, false).expect("demos");
    let returns: Vec<(Method, f64)> = std::thread::scope(|s| {
        let handles: Vec<_> = [Method::Dac, Method::Sqil]
            .into_iter()
            .map(|m| {
                let (d, out) = (&demos, tmp.path().join(m.name()));
                s.spawn(move || (m, learn(m, d, &out, STEPS)))
            })
            .collect();
        handles
            .into_iter()
            .map(|h| h.join().expect("a run panicked"))
            .collect()
    });
    for (m, r) in returns {
        assert!(r >= BAR, "{m}: greedy {r:.1}");
    }
}

/// Environment steps of the imitation test.
const STEPS: u64 = 30_000;
/// The greedy return the imitation test asks for (0.8 normalized).
const BAR: f64 = 400.0;
