//! Checkpoints written before the MLP engine still load. `fixtures/candle-gail-mlp` is a GAIL run
//! on CartPole-v1 with the MLP discriminator (4,096 steps), written by commit 263746a, whose
//! policy, value function and discriminator were candle networks trained with candle's Adam:
//! it restores into today's learner, every network's parameters and moments come back as saved,
//! and training goes on from it.

use imitate::imitation::gail::Gail;
use imitate::trainer::Trainer;
use imitate_experiments::pipeline::{self, TrainConfig};
use imitate_experiments::run::RunDir;
use std::path::Path;

#[test]
fn a_gail_checkpoint_of_the_candle_networks_resumes() {
    let fixture = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/candle-gail-mlp");
    let run = RunDir::open(&fixture, false, true).expect("the fixture run");
    let config: TrainConfig = run.read_config().expect("config.json");
    let gail_cfg = config.gail.clone().expect("a GAIL run");
    let tmp = tempfile::tempdir().expect("tmp");
    let demos = tmp.path().join("demos.npz");
    let expert = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../experts/CartPole-v1");
    pipeline::record_demos(&expert, 4, 0, false, &demos, false).expect("demos");
    let d = pipeline::load_demos_for(&demos, "CartPole-v1").expect("load");
    let mut gail = Gail::new("CartPole-v1", &d, gail_cfg, config.seed, 8_192).expect("gail");
    let file = run.load_checkpoint().expect("checkpoint");
    gail.restore(&file.reader().nested("trainer").expect("trainer"))
        .expect("restores");
    assert_eq!(gail.env_steps(), 4_096);
    let (tensors, _) = gail.checkpoint().expect("checkpoint").into_parts();
    let mut names: Vec<&String> = file.tensors.keys().collect();
    names.sort();
    for k in names {
        let as_f64 = |t: &candle_core::Tensor| -> Vec<f64> {
            let t = t.to_dtype(candle_core::DType::F64).expect("f64");
            t.flatten_all().expect("f").to_vec1::<f64>().expect("v")
        };
        let saved = as_f64(&file.tensors[k]);
        let now = as_f64(
            tensors
                .get(k)
                .unwrap_or_else(|| panic!("`{k}` is no longer written")),
        );
        assert_eq!(saved, now, "`{k}` came back as saved");
    }
    assert!(tensors.keys().any(|k| k.starts_with("disc/disc.l0")));
    gail.iterate().expect("trains on");
    assert!(gail.env_steps() > 4_096);
}
