//! AIRL's discriminator (`imitation::airl`): its rows, its logits against a hand computation on
//! linear networks, its gradients against central finite differences, and the saved reward.

use candle_core::Tensor;
use imitate::imitation::airl::{self, AirlNet, AirlSpec, AirlWork};
use imitate::imitation::learned_reward::{LearnedReward, RewardTerms, REWARD_META};
use imitate::nn::Activation;
use imitate_envs::Space;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::collections::HashMap;
use std::path::Path;

const SPEC: AirlSpec = AirlSpec {
    state_only: true,
    gamma: 0.9,
};

fn net(obs_dim: usize, hidden: &[usize], spec: AirlSpec, seed: u64) -> AirlNet {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    AirlNet::new(
        "disc",
        obs_dim,
        (2, true),
        (hidden, Activation::Tanh),
        spec,
        &mut rng,
    )
}

#[test]
fn rows_carry_each_transition_and_absorbing_states_replace_terminal_ones() {
    let (obs, next) = ([1.0, 2.0, 3.0, 4.0], [5.0, 6.0, 7.0, 8.0]);
    let t = [false, true];
    assert_eq!(
        airl::rows(&obs, &next, &t, 2, false),
        vec![1.0, 2.0, 5.0, 6.0, 0.0, 3.0, 4.0, 7.0, 8.0, 1.0]
    );
    // Flagged states; the terminal step leads to the absorbing state and is not terminated.
    let abs = airl::rows(&obs, &next, &t, 2, true);
    assert_eq!(
        abs,
        vec![
            1.0, 2.0, 0.0, 5.0, 6.0, 0.0, 0.0, //
            3.0, 4.0, 0.0, 0.0, 0.0, 1.0, 0.0
        ]
    );
    assert_eq!(
        airl::absorbing_row(2),
        vec![0.0, 0.0, 1.0, 0.0, 0.0, 1.0, 0.0]
    );
    let pairs = imitate::imitation::discriminator::Batch {
        obs: abs,
        actions: vec![0.0, 1.0],
        hist_len: vec![0, 0],
        ..Default::default()
    };
    let stored = airl::absorbing_rows(&pairs, &t, 2, 1);
    assert_eq!(
        stored.len(),
        3,
        "the absorbing transition follows the terminal one"
    );
    assert_eq!(&stored.obs[14..], airl::absorbing_row(2).as_slice());
    assert_eq!(stored.actions, vec![0.0, 1.0, 0.0]);
    assert_eq!(airl::states(&stored.obs, 3)[..3], [1.0, 2.0, 0.0]);
}

fn linear(g_w: &[f32], g_b: f32, h_w: &[f32], h_b: f32) -> HashMap<String, Tensor> {
    let dev = candle_core::Device::Cpu;
    let t = |v: &[f32], s: &[usize]| Tensor::from_slice(v, s, &dev).expect("tensor");
    HashMap::from([
        ("disc_g.l0.weight".into(), t(g_w, &[1, g_w.len()])),
        ("disc_g.l0.bias".into(), t(&[g_b], &[1])),
        ("disc_h.l0.weight".into(), t(h_w, &[1, h_w.len()])),
        ("disc_h.l0.bias".into(), t(&[h_b], &[1])),
    ])
}

/// `x = log pi - (g(s) + gamma (1 - t) h(s') - h(s))` with `g(s) = 2 s0 - s1 + 0.5`,
/// `h(s) = s0 + 3 s1 - 1`, by hand.
#[test]
fn logits_are_log_pi_minus_the_shaped_reward() {
    let mut n = net(2, &[], SPEC, 0);
    n.load(
        &linear(&[2.0, -1.0], 0.5, &[1.0, 3.0], -1.0),
        "",
        Path::new("test"),
    )
    .expect("load");
    let rows = airl::rows(
        &[1.0, 2.0, 0.5, -1.0],
        &[0.0, 1.0, 2.0, 2.0],
        &[false, true],
        2,
        false,
    );
    let mut w = AirlWork::default();
    let g = n.reward(&rows, &[0.0, 1.0], &mut w).expect("g");
    assert_eq!(g, vec![0.5, 2.5]);
    // h(s) = 6, -3.5; h(s') = 2 (the second is terminated: no h(s')).
    let f = n.shaped(&rows, &[0.0, 1.0], &mut w).expect("f");
    assert_eq!(f, vec![0.5 + 0.9 * 2.0 - 6.0, 2.5 + 3.5]);
    let x = n
        .logits(&rows, &[0.0, 1.0], &[-0.5, -1.0], &mut w)
        .expect("x");
    assert_eq!(x, vec![-0.5 - f[0], -1.0 - f[1]]);
    let err = n.logits(&rows, &[0.0, 1.0], &[-0.5], &mut w).unwrap_err();
    assert!(err.to_string().contains("log-probability"), "{err}");
}

/// The gradients of `L = sum_i c_i x_i` by every parameter of `g` and `h` against central
/// differences, with hidden layers, a state-action `g` and a terminated transition.
#[test]
fn backward_matches_finite_differences() {
    let spec = AirlSpec {
        state_only: false,
        gamma: 0.95,
    };
    let n = net(3, &[5], spec, 7);
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let draw = |rng: &mut ChaCha8Rng, k: usize| -> Vec<f32> {
        use rand::Rng;
        (0..k).map(|_| rng.random_range(-1.0f32..1.0)).collect()
    };
    let (obs, next) = (draw(&mut rng, 12), draw(&mut rng, 12));
    let rows = airl::rows(&obs, &next, &[false, true, false, false], 3, false);
    let actions = [0.0, 1.0, 1.0, 0.0];
    let log_pi = draw(&mut rng, 4);
    let c = [0.3f32, -1.2, 0.7, 0.5];
    let mut w = AirlWork::default();
    n.logits(&rows, &actions, &log_pi, &mut w).expect("x");
    n.backward(&c, &mut w);
    let analytic: Vec<Vec<f32>> = n.grads(&w).iter().map(|g| g.to_vec()).collect();
    let loss = |n: &AirlNet| -> f64 {
        let mut w = AirlWork::default();
        let x = n.logits(&rows, &actions, &log_pi, &mut w).expect("x");
        x.iter().zip(&c).map(|(&x, &c)| (x * c) as f64).sum()
    };
    let eps = 1e-2f32;
    let mut checked = 0;
    for (p, grad) in analytic.iter().enumerate() {
        for (j, &a) in grad.iter().enumerate() {
            let mut plus = n.clone();
            plus.params_mut()[p][j] += eps;
            let mut minus = n.clone();
            minus.params_mut()[p][j] -= eps;
            let fd = (loss(&plus) - loss(&minus)) / (2.0 * eps as f64);
            let a = a as f64;
            assert!(
                (fd - a).abs() <= 2e-3 + 2e-3 * a.abs(),
                "parameter {p}[{j}]: finite differences {fd}, backward {a}"
            );
            checked += 1;
        }
    }
    assert!(checked > 50, "{checked} parameters checked");
}

#[test]
fn a_saved_reward_loads_with_the_same_values_and_checks_where_it_is_used() {
    let dir = tempfile::tempdir().expect("tmp");
    let n = net(5, &[4], SPEC, 3);
    let space = Space::Discrete { n: 2 };
    // With absorbing states the networks see flagged states: width 4 + 1.
    let saved = LearnedReward::new(&n, "CartPole-v1", &space, (&[4], Activation::Tanh), true);
    saved.save(dir.path()).expect("save");
    let mut loaded = LearnedReward::load(dir.path()).expect("load");
    assert_eq!(loaded.meta, saved.meta);
    assert_eq!(loaded.meta.obs_dim, 4);
    let obs = [0.1, -0.2, 0.3, 0.0, 0.5, 0.5, -0.5, 0.2];
    let next = [0.2, -0.1, 0.2, 0.1, 0.4, 0.6, -0.4, 0.1];
    let (t, a) = ([false, true], [1.0, 0.0]);
    let base = loaded
        .rewards((&obs, &a, &next), &t, RewardTerms::Base, 0.5)
        .expect("rewards");
    // By hand from the networks: g of the flagged states, plus gamma r_a / (1 - gamma) = r_a at
    // the terminal step, r_a = g(absorbing state).
    let mut w = AirlWork::default();
    let rows = airl::rows(&obs, &next, &t, 4, true);
    let g = n.reward(&rows, &a, &mut w).expect("g");
    let r_a = n
        .reward(&airl::absorbing_row(4), &[0.0], &mut w)
        .expect("r_a")[0];
    assert_eq!(base, vec![g[0], g[1] + r_a]);
    let shaped = loaded
        .rewards((&obs, &a, &next), &t, RewardTerms::Shaped, 0.5)
        .expect("shaped");
    assert_ne!(shaped, base);

    assert!(loaded.check_fits("CartPole-v1", 4, &space).is_ok());
    let err = loaded
        .check_fits("Acrobot-v1", 6, &Space::Discrete { n: 3 })
        .unwrap_err();
    assert!(err.to_string().contains("CartPole-v1"), "{err}");

    let meta = dir.path().join(REWARD_META);
    let text = std::fs::read_to_string(&meta).expect("meta");
    std::fs::write(
        &meta,
        text.replace("\"format_version\": 1", "\"format_version\": 9"),
    )
    .expect("write");
    let err = LearnedReward::load(dir.path()).err().expect("refused");
    assert!(err.to_string().contains("format_version 9"), "{err}");
    let empty = tempfile::tempdir().expect("tmp");
    let err = LearnedReward::load(empty.path()).err().expect("refused");
    assert!(err.to_string().contains("--algo airl"), "{err}");
}
