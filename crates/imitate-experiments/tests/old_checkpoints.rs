//! Checkpoints written by earlier versions still load: before the MLP engine, and before
//! LunarLander snapshots. `fixtures/candle-gail-mlp` is a GAIL run
//! on CartPole-v1 with the MLP discriminator (4,096 steps), written by commit 263746a, whose
//! policy, value function and discriminator were candle networks trained with candle's Adam:
//! it restores into today's learner, every network's parameters and moments come back as saved,
//! and training goes on from it.

use imitate::imitation::gail::Gail;
use imitate::trainer::Trainer;
use imitate_experiments::pipeline::{self, TrainConfig};
use imitate_experiments::run::RunDir;
use std::path::{Path, PathBuf};

/// A copy of fixture `name` in `tmp` (opening a run locks its directory: the fixture stays as
/// committed).
fn fixture(name: &str, tmp: &Path) -> PathBuf {
    let from = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures")
        .join(name);
    let to = tmp.join(name);
    std::fs::create_dir_all(&to).expect("mkdir");
    for f in std::fs::read_dir(&from).expect("fixture") {
        let f = f.expect("entry");
        std::fs::copy(f.path(), to.join(f.file_name())).expect("copy");
    }
    to
}

#[test]
fn a_gail_checkpoint_of_the_candle_networks_resumes() {
    let tmp = tempfile::tempdir().expect("tmp");
    let fixture = fixture("candle-gail-mlp", tmp.path());
    let run = RunDir::open(&fixture, false, true).expect("the fixture run");
    let config: TrainConfig = run.read_config().expect("config.json");
    let gail_cfg = config.gail.clone().expect("a GAIL run");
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

/// `fixtures/box2d-sqil-before-snapshots` is a SQIL run on LunarLanderContinuous-v3 (2,000
/// steps, 16-unit networks, reproducible kernels) written by a build of commit 0c909f4, before LunarLander
/// could snapshot its episodes: its checkpoint saves the environment as `null`. It resumes
/// exactly all the same (regenerating the replay buffer rebuilds the world, checked on what the
/// checkpoint has), and as a run made without absorbing states, how it was trained: trained on
/// to 3,000 steps it equals today's run straight to 3,000 with the same settings.
#[test]
fn a_lunar_lander_checkpoint_without_a_snapshot_resumes_exactly() {
    use imitate::imitation::sqil::Sqil;
    use imitate_experiments::run;
    let tmp = tempfile::tempdir().expect("tmp");
    let fixture = fixture("box2d-sqil-before-snapshots", tmp.path());
    let config: TrainConfig = run::read_config(&fixture).expect("config.json");
    let saved_digest: serde_json::Value = serde_json::from_str::<serde_json::Value>(
        &std::fs::read_to_string(fixture.join(run::CONFIG)).expect("config"),
    )
    .expect("json")[run::DEMOS_DIGEST]
        .clone();
    let sqil_cfg = config.sqil.clone().expect("a SQIL run");
    assert!(
        !sqil_cfg.absorbing,
        "saved before absorbing states: without them"
    );
    let demos = tmp.path().join("demos.npz");
    let env = "LunarLanderContinuous-v3";
    let expert = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../experts")
        .join(env);
    pipeline::record_demos(&expert, 1, 0, false, &demos, false).expect("demos");
    let d = pipeline::load_demos_for(&demos, env).expect("load");
    assert_eq!(
        saved_digest,
        d.digest(),
        "the demonstrations it was trained on"
    );
    let make = || Sqil::new(env, &d, sqil_cfg.clone(), config.seed).expect("sqil");
    let mut resumed = make();
    let file = RunDir::open(&fixture, false, true)
        .expect("the fixture run")
        .load_checkpoint()
        .expect("checkpoint");
    resumed
        .restore(&file.reader().nested("trainer").expect("trainer"))
        .expect("restores");
    assert_eq!(resumed.env_steps(), 2_000);
    let mut straight = make();
    for _ in 0..2 {
        straight.iterate().expect("straight");
    }
    let (a, b) = (
        straight.iterate().expect("a"),
        resumed.iterate().expect("b"),
    );
    assert_eq!(a, b, "the third iteration's row");
    let (ta, sa) = straight.checkpoint().expect("a").into_parts();
    let (tb, sb) = resumed.checkpoint().expect("b").into_parts();
    assert_eq!(sa, sb);
    for (k, t) in &ta {
        let x = t.flatten_all().expect("f").to_vec1::<f32>().expect("v");
        let y = tb[k].flatten_all().expect("f").to_vec1::<f32>().expect("v");
        assert_eq!(x, y, "{k}");
    }
}
