//! SAC with its twin Q-networks on two threads gives the numbers of one thread, bit for bit
//! (each network's arithmetic is the same wherever it runs).

use imitate::nn::engine;
use imitate::rl::{Sac, SacConfig};
use imitate::trainer::Trainer;

fn run() -> (Vec<String>, Vec<(String, Vec<f32>)>) {
    let config = SacConfig {
        learning_starts: 200,
        steps_per_iteration: 100,
        hidden: vec![64, 64],
        batch_size: 64,
        ..SacConfig::default()
    };
    let mut sac = Sac::new("LunarLanderContinuous-v3", config, 3).expect("sac");
    let rows = (0..4)
        .map(|_| format!("{:?}", sac.iterate().expect("iterate").0))
        .collect();
    let (tensors, _) = sac.checkpoint().expect("checkpoint").into_parts();
    let mut t: Vec<(String, Vec<f32>)> = tensors
        .into_iter()
        .filter(|(k, _)| !k.starts_with("replay"))
        .map(|(k, v)| (k, v.flatten_all().expect("f").to_vec1::<f32>().expect("v")))
        .collect();
    t.sort_by(|a, b| a.0.cmp(&b.0));
    (rows, t)
}

#[test]
fn two_threads_give_the_numbers_of_one() {
    engine::set_threads(1);
    let one = run();
    engine::set_threads(2);
    // The test harness's global pool has one thread (`.cargo/config.toml`): give it two.
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .expect("pool");
    let two = pool.install(run);
    engine::set_threads(1);
    assert_eq!(one.0, two.0, "metrics");
    assert_eq!(one.1, two.1, "parameters and moments");
}
