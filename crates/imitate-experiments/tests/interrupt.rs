//! A stop requested from outside the loop (`imitate::interrupt`, Ctrl-C from Python): training
//! ends after the current iteration with its checkpoint saved and `Error::Interrupted`, the
//! request stands for any other run until cleared, and the resumed run equals one run straight
//! through; BC, which keeps no checkpoint, says it starts again. (Its own test binary: the request is
//! process-wide, and would stop other tests' runs.)

use imitate::divergence::DivergenceGuard;
use imitate::imitation::gail::{Gail, GailConfig};
use imitate::rl::PpoConfig;
use imitate::Error;
use imitate_experiments::pipeline::{self, OutputMode};
use imitate_experiments::run::{self, RunDir};
use std::path::{Path, PathBuf};

fn demos(dir: &Path) -> PathBuf {
    let mut cfg = pipeline::ExpertConfig::ppo("CartPole-v1", 3, 4096, PpoConfig::default());
    cfg.eval_episodes = 2;
    pipeline::train_expert(cfg, &dir.join("expert"), OutputMode::default(), &mut |_| {})
        .expect("expert");
    let p = dir.join("demos.npz");
    pipeline::record_demos(&dir.join("expert"), 4, 0, false, &p, false).expect("demos");
    p
}

fn gail(demos: &Path) -> Gail {
    let d = pipeline::load_demos_for(demos, "CartPole-v1").expect("demos");
    Gail::new("CartPole-v1", &d, GailConfig::default(), 5, 4096).expect("gail")
}

fn metrics(dir: &Path) -> Vec<String> {
    let text = std::fs::read_to_string(dir.join(run::METRICS)).expect("metrics");
    imitate_experiments::clocks::without_clocks(&text)
}

#[test]
fn a_requested_stop_saves_the_checkpoint_and_resumes_exactly() {
    let tmp = tempfile::tempdir().expect("tmp");
    let demos = demos(tmp.path());
    let guard = DivergenceGuard::DEFAULT;
    let straight = tmp.path().join("straight");
    let run = RunDir::open(&straight, false, false).expect("open");
    run::train(&mut gail(&demos), &run, 4096, 0, false, &guard, &mut |_| {}).expect("train");

    let cut = tmp.path().join("cut");
    let run = RunDir::open(&cut, false, false).expect("open");
    let mut ticks = 0;
    let err = run::train(&mut gail(&demos), &run, 4096, 0, false, &guard, &mut |_| {
        ticks += 1;
        if ticks == 3 {
            imitate::interrupt::request();
        }
    })
    .expect_err("stopped");
    assert!(
        matches!(&err, Error::Interrupted { at, checkpoint: true } if at == "iteration 3"),
        "{err}"
    );
    assert!(
        err.to_string().contains("--resume") && !err.to_string().contains("BC"),
        "{err}"
    );
    // The request stands until cleared: a run begun meanwhile stops after its first iteration
    // (a reproduction's other runs stop on the same request).
    assert!(imitate::interrupt::requested(), "the request stands");
    let other = RunDir::open(&tmp.path().join("other"), false, false).expect("open");
    let err = run::train(
        &mut gail(&demos),
        &other,
        4096,
        0,
        false,
        &guard,
        &mut |_| {},
    )
    .expect_err("stopped too");
    assert!(
        matches!(&err, Error::Interrupted { at, checkpoint: true } if at == "iteration 1"),
        "{err}"
    );
    imitate::interrupt::clear();
    assert!(!imitate::interrupt::requested(), "cleared");
    // checkpoint_every 0 would save only at the end: the stop saved iteration 3 itself.
    let state = run.load_checkpoint().expect("checkpoint").state;
    assert_eq!(state["iteration"], 3);
    assert_eq!(metrics(&cut).len(), 4);
    drop(run);
    let run = RunDir::open(&cut, false, true).expect("resume");
    run::train(&mut gail(&demos), &run, 4096, 0, true, &guard, &mut |_| {}).expect("resumed");
    assert_eq!(metrics(&cut), metrics(&straight));

    // BC keeps no checkpoint: a stop ends it after the current epoch, and says it starts again.
    let bc = pipeline::TrainConfig::for_method(
        imitate::imitation::Method::Bc,
        "CartPole-v1",
        demos,
        0,
        1,
        PpoConfig::default(),
    );
    let mut epochs = 0;
    let err = pipeline::train_imitation(
        bc,
        &tmp.path().join("bc"),
        OutputMode::default(),
        &mut |_| {
            epochs += 1;
            if epochs == 2 {
                imitate::interrupt::request();
            }
        },
    )
    .expect_err("stopped");
    imitate::interrupt::clear();
    assert!(
        matches!(&err, Error::Interrupted { at, checkpoint: false } if at == "epoch 2"),
        "{err}"
    );
    let msg = err.to_string();
    assert!(
        msg.contains("BC keeps no checkpoint") && !msg.contains("--resume"),
        "{msg}"
    );
}
