//! PPO's engine networks against the candle [`Actor`] and [`Critic`] they replace, for both
//! heads (categorical, diagonal Gaussian) and both kernel paths: the same actions from the same
//! generator, the same log-probabilities and entropies, and the same gradients of the whole
//! minibatch loss (clipped surrogate, entropy bonus, value MSE; candle's autodiff of the code
//! PPO ran before) within 1e-5 relative; and checkpoints with the candle networks' layout.

use candle_core::{Device, Tensor};
use imitate::checkpoint::Restore;
use imitate::nn::engine::Tape;
use imitate::nn::MlpSpec;
use imitate::nn::{set_kernel_path, Activation, Adam, AdamConfig, InputTransform, KernelPath};
use imitate::policy::{Actor, ActorSpec, Critic};
use imitate::rl::ppo::update::{Batch, Loss, LossConfig};
use imitate::rl::ppo::{PolicyEval, PpoPolicy, ValueNet};
use imitate::rl::{Ppo, PpoConfig};
use imitate_envs::Space;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::path::Path;
use std::sync::Mutex;

/// The kernel path is process-wide: tests that set it take turns.
static PATH: Mutex<()> = Mutex::new(());

const OBS: usize = 6;
const HIDDEN: [usize; 2] = [24, 16];

fn spaces() -> [Space; 2] {
    [
        Space::Discrete { n: 4 },
        Space::Box {
            low: vec![-1.0; 3],
            high: vec![1.0; 3],
        },
    ]
}

fn spec(space: &Space) -> ActorSpec {
    ActorSpec {
        obs_dim: OBS,
        action_space: space.clone(),
        hidden: HIDDEN.to_vec(),
        activation: Activation::Tanh,
        input_transform: false,
        squashed: false,
    }
}

fn flat(t: &Tensor) -> Vec<f32> {
    t.flatten_all()
        .expect("flat")
        .to_vec1::<f32>()
        .expect("vec")
}

/// `|a - b| / max(|b|, 1e-3) < tol` elementwise.
fn close(a: &[f32], b: &[f32], tol: f32, what: &str) {
    close_floor(a, b, tol, 1e-3, what);
}

/// `|a - b| / max(|b|, floor) < tol` elementwise.
fn close_floor(a: &[f32], b: &[f32], tol: f32, floor: f32, what: &str) {
    assert_eq!(a.len(), b.len(), "{what}: lengths");
    for (i, (&x, &y)) in a.iter().zip(b).enumerate() {
        let e = (x - y).abs() / y.abs().max(floor);
        assert!(e < tol, "{what}[{i}]: {x} vs {y} ({e})");
    }
}

fn random(n: usize, lo: f32, hi: f32, rng: &mut ChaCha8Rng) -> Vec<f32> {
    (0..n).map(|_| rng.random_range(lo..hi)).collect()
}

/// A candle policy and value function with an input map, and their engine copies.
fn networks(space: &Space, seed: u64) -> (Actor, Critic, PpoPolicy, ValueNet) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut actor = Actor::new(spec(space), &mut rng).expect("actor");
    let mut critic = Critic::new(OBS, &HIDDEN, Activation::Tanh, &mut rng).expect("critic");
    // Larger logits and log-stds than a fresh policy's, so the distributions are not uniform.
    for (k, v) in actor.params.vars() {
        if k.starts_with("actor.l2.") {
            v.set(&(v.as_tensor() * 60.0).expect("scale")).expect("set");
        } else if k == "actor.log_std" {
            let ls = random(v.elem_count(), -0.7, 0.5, &mut rng);
            v.set(&Tensor::from_slice(&ls, v.dims(), &Device::Cpu).expect("t"))
                .expect("set");
        }
    }
    let t = InputTransform::new(
        random(OBS, 0.5, 2.0, &mut rng),
        random(OBS, -0.5, 0.5, &mut rng),
    )
    .expect("map")
    .with_clip(2.5)
    .expect("clip");
    actor.set_input_transform(Some(t.clone()));
    critic.set_input_transform(Some(t.clone()));
    let policy = PpoPolicy::from_actor(&actor).expect("engine policy");
    let vspec = MlpSpec {
        input: OBS,
        hidden: HIDDEN.to_vec(),
        output: 1,
        activation: Activation::Tanh,
    };
    let mut value = ValueNet::from_critic(&critic, &vspec).expect("engine value");
    value.set_input_transform(Some(t));
    (actor, critic, policy, value)
}

/// `(policy_loss, value_loss, entropy, actor grads by name, critic grads by name)`.
type Reference = (f32, f32, f32, Named, Named);
/// Gradients by parameter name.
type Named = Vec<(String, Vec<f32>)>;

/// Candle's autodiff of PPO's minibatch loss, as `Ppo::minibatch_step` computed it before the
/// engine: `(policy_loss, value_loss, entropy, actor grads by name, critic grads by name)`.
fn candle_loss(actor: &Actor, critic: &Critic, mb: &Batch, cfg: &LossConfig) -> Reference {
    let dev = Device::Cpu;
    let n = mb.old_logp.len();
    let o = Tensor::from_slice(&mb.obs, (n, OBS), &dev).expect("obs");
    let a = actor.action_tensor(&mb.acts).expect("acts");
    let mut adv = Tensor::from_slice(&mb.adv, n, &dev).expect("adv");
    if cfg.normalize_advantage {
        let mean = adv.mean_all().expect("mean");
        let centred = adv.broadcast_sub(&mean).expect("centre");
        let std = (centred.sqr().expect("sq").sum_all().expect("sum") / (n - 1) as f64)
            .expect("div")
            .sqrt()
            .expect("sqrt");
        adv = centred
            .broadcast_div(&(std + 1e-8).expect("eps"))
            .expect("norm");
    }
    let ev = actor.evaluate(&o, &a).expect("evaluate");
    let old = Tensor::from_slice(&mb.old_logp, n, &dev).expect("old");
    let ratio = (&ev.log_prob - old).expect("lr").exp().expect("exp");
    let clipped = ratio
        .clamp(1.0 - cfg.clip_range, 1.0 + cfg.clip_range)
        .expect("clamp");
    let surr1 = (&adv * &ratio).expect("s1");
    let surr2 = (&adv * &clipped).expect("s2");
    let pl = surr1
        .minimum(&surr2)
        .expect("min")
        .mean_all()
        .expect("mean")
        .neg()
        .expect("neg");
    let entropy = ev.entropy.mean_all().expect("entropy");
    let actor_loss = (&pl - (&entropy * cfg.ent_coef).expect("ent")).expect("actor loss");
    let v = critic.forward(&o).expect("values");
    let ret = Tensor::from_slice(&mb.ret, n, &dev).expect("ret");
    let vl = (v - ret)
        .expect("d")
        .sqr()
        .expect("sq")
        .mean_all()
        .expect("vl");
    let grads = (&actor_loss + &vl)
        .expect("total")
        .backward()
        .expect("backward");
    let of = |store: &imitate::nn::ParamStore| -> Named {
        store
            .vars()
            .map(|(k, v)| (k.clone(), flat(grads.get(v.as_tensor()).expect("grad"))))
            .collect()
    };
    let scalar = |t: &Tensor| t.to_scalar::<f32>().expect("scalar");
    (
        scalar(&pl),
        scalar(&vl),
        scalar(&entropy),
        of(&actor.params),
        of(&critic.params),
    )
}

#[test]
fn acting_matches_the_candle_actor() {
    let _guard = PATH.lock().unwrap_or_else(|e| e.into_inner());
    for path in [KernelPath::Reproducible, KernelPath::Native] {
        set_kernel_path(path);
        for space in spaces() {
            let (actor, critic, policy, mut value) = networks(&space, 3);
            let mut rng = ChaCha8Rng::seed_from_u64(11);
            let obs = random(29 * OBS, -3.0, 3.0, &mut rng);
            let (mut r1, mut r2) = (ChaCha8Rng::seed_from_u64(5), ChaCha8Rng::seed_from_u64(5));
            let (want_a, want_lp) = actor.act(&obs, Some(&mut r1)).expect("candle act");
            let (mut tape, mut ev) = (Tape::new(), PolicyEval::default());
            let (a, lp) = policy
                .act(&obs, Some(&mut r2), &mut tape, &mut ev)
                .expect("engine act");
            assert_eq!(
                r1.random::<u64>(),
                r2.random::<u64>(),
                "{space:?}: same draws"
            );
            close(&a, &want_a, 1e-5, &format!("{path:?} {space:?} actions"));
            close(
                &lp,
                &want_lp,
                1e-5,
                &format!("{path:?} {space:?} log-probs"),
            );
            let (mode, _) = actor.act(&obs, None).expect("candle mode");
            let (emode, _) = policy.act(&obs, None, &mut tape, &mut ev).expect("mode");
            close(&emode, &mode, 1e-5, &format!("{path:?} {space:?} modes"));
            let want_v = critic.values(&obs, OBS).expect("values");
            let v = value.forward(&obs, &mut Tape::new()).to_vec();
            close(&v, &want_v, 1e-5, &format!("{path:?} values"));
        }
    }
}

/// A minibatch on which some ratios are clipped and some are not, from the policy's own
/// actions.
fn minibatch(policy: &PpoPolicy, n: usize, seed: u64) -> Batch {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let obs = random(n * OBS, -3.0, 3.0, &mut rng);
    let (acts, lp) = policy
        .act(
            &obs,
            Some(&mut rng),
            &mut Tape::new(),
            &mut PolicyEval::default(),
        )
        .expect("act");
    let mut old_logp = lp.clone();
    for (i, l) in old_logp.iter_mut().enumerate() {
        // A third unchanged (ratio 1, the tie of min and clamp), the rest moved by up to 0.5.
        if i % 3 != 0 {
            *l += rng.random_range(-0.5f32..0.5);
        }
    }
    Batch {
        obs,
        acts,
        old_logp,
        adv: random(n, -2.0, 2.0, &mut rng),
        ret: random(n, -1.0, 3.0, &mut rng),
        obs_dim: OBS,
        act_width: policy.action_width(),
    }
}

#[test]
fn the_minibatch_loss_gradient_matches_candle_autodiff() {
    let _guard = PATH.lock().unwrap_or_else(|e| e.into_inner());
    for path in [KernelPath::Reproducible, KernelPath::Native] {
        set_kernel_path(path);
        for space in spaces() {
            for normalize_advantage in [true, false] {
                let (actor, critic, policy, mut value) = networks(&space, 8);
                let cfg = LossConfig {
                    clip_range: 0.2,
                    ent_coef: 0.05,
                    normalize_advantage,
                };
                let mut mb = minibatch(&policy, 64, 21);
                let (pl, vl, ent, ga, gc) = candle_loss(&actor, &critic, &mb, &cfg);
                let mut loss = Loss::new(&policy, &value);
                let lv = loss
                    .compute(&policy, &mut value, &mut mb, &cfg)
                    .expect("engine loss");
                let what = format!("{path:?} {space:?} norm={normalize_advantage}");
                assert!(lv.surrogate.clip_fraction > 0.1, "{what}: some clipped");
                // The losses are means of terms of order 1 whose sum may cancel to near 0 (the
                // normalized advantages sum to 0), summed in another order than candle's: their
                // error is relative to the terms' scale.
                let scalars = [lv.surrogate.policy_loss, lv.value_loss, lv.entropy];
                close_floor(
                    &scalars,
                    &[pl, vl, ent],
                    1e-5,
                    0.1,
                    &format!("{what} losses"),
                );
                let names: Vec<String> =
                    policy.param_shapes().into_iter().map(|(k, _)| k).collect();
                assert_eq!(names.len(), ga.len(), "{what}: actor parameters");
                for ((name, g), (want_name, want)) in names.iter().zip(loss.policy_grads()).zip(&ga)
                {
                    assert_eq!(name, want_name, "{what}: the candle store's order");
                    close(g, want, 1e-5, &format!("{what} d/d{name}"));
                }
                let vnames: Vec<String> =
                    value.net().named().into_iter().map(|(k, _, _)| k).collect();
                for ((name, g), (want_name, want)) in vnames.iter().zip(loss.value_grads()).zip(&gc)
                {
                    assert_eq!(name, want_name, "{what}: the critic's order");
                    close(g, want, 1e-5, &format!("{what} d/d{name}"));
                }
            }
        }
    }
}

/// The tensor names a PPO checkpoint held when its networks and optimisers were candle's.
fn candle_layout(env: &str) -> Vec<String> {
    let venv = imitate_envs::make(env).expect("env");
    let cfg = PpoConfig::default();
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let s = ActorSpec {
        obs_dim: venv.observation_space().flat_dim(),
        action_space: venv.action_space().clone(),
        hidden: cfg.hidden.clone(),
        activation: cfg.activation,
        input_transform: false,
        squashed: false,
    };
    let actor = Actor::new(s, &mut rng).expect("actor");
    let critic = Critic::new(
        venv.observation_space().flat_dim(),
        &cfg.hidden,
        cfg.activation,
        &mut rng,
    )
    .expect("critic");
    let mut ck = imitate::checkpoint::Checkpoint::new();
    ck.put("actor", &actor.params).expect("actor");
    ck.put("critic", &critic.params).expect("critic");
    let adam = AdamConfig::with_lr(1e-3);
    ck.put("actor_opt", &Adam::new(&actor.params, adam))
        .expect("actor opt");
    ck.put("critic_opt", &Adam::new(&critic.params, adam))
        .expect("critic opt");
    let mut keys: Vec<String> = ck.tensors.keys().cloned().collect();
    keys.sort();
    keys
}

#[test]
fn checkpoints_keep_the_candle_layout_and_candle_weights_restore() {
    for env in ["CartPole-v1", "LunarLanderContinuous-v3"] {
        let mut ppo = Ppo::new(env, PpoConfig::default(), 4, 10_000).expect("ppo");
        ppo.collect().expect("collect");
        let rewards = ppo.rollout().env_rewards.clone();
        ppo.update(&rewards).expect("update");
        let (mut tensors, state) = ppo.checkpoint().expect("checkpoint").into_parts();
        let mut keys: Vec<String> = tensors
            .keys()
            .filter(|k| {
                ["actor/", "critic/", "actor_opt/", "critic_opt/"]
                    .iter()
                    .any(|p| k.starts_with(p))
            })
            .cloned()
            .collect();
        keys.sort();
        assert_eq!(keys, candle_layout(env), "{env}");
        // Weights written by a candle policy (another seed's) load into the engine.
        let other = Ppo::new(env, PpoConfig::default(), 99, 10_000).expect("ppo");
        let candle_actor = other.actor();
        for (k, v) in candle_actor.params.vars() {
            tensors.insert(format!("actor/{k}"), v.as_tensor().clone());
        }
        let mut b = Ppo::new(env, PpoConfig::default(), 1, 10_000).expect("ppo");
        b.restore(&Restore::new(&tensors, &state, Path::new("mem")))
            .expect("restore");
        let obs = vec![0.1f32; b.obs_dim() * 5];
        let (want, _) = candle_actor.act(&obs, None).expect("candle");
        let (got, _) = b
            .policy()
            .act(&obs, None, &mut Tape::new(), &mut PolicyEval::default())
            .expect("engine");
        close(&got, &want, 1e-5, &format!("{env}: restored policy"));
        for (k, v) in b.actor().params.vars() {
            let (_, w) = candle_actor
                .params
                .vars()
                .find(|(n, _)| *n == k)
                .expect("same names");
            assert_eq!(flat(v.as_tensor()), flat(w.as_tensor()), "{env}: {k}");
        }
    }
}
