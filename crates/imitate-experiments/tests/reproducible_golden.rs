//! The reproducible kernel path gives the same numbers on every x86-64 CPU: short seeded runs of
//! PPO and GAIL with the attention discriminator (CartPole-v1) and SAC (LunarLanderContinuous-v3)
//! must reproduce, bit for bit, the metrics recorded in `golden/reproducible.txt`. Those were
//! recorded on an Intel Xeon (AVX-512); CI on any other CPU (an AMD EPYC with AVX2 only, say)
//! checks them there. MuJoCo is left out: its library is a binary of its own.
//!
//! To record them anew after a change that is meant to change the numbers:
//! `IMITATE_BLESS=1 cargo test --release -p imitate-experiments --test reproducible_golden`, then say why in
//! the commit.

use imitate::imitation::discriminator::DiscKind;
use imitate::imitation::gail::{Gail, GailConfig, DEFAULT_HISTORY};
use imitate::nn::{set_kernel_path, KernelPath};
use imitate::rl::{Ppo, PpoConfig, Sac, SacConfig};
use imitate::trainer::Trainer;
use imitate_experiments::pipeline;
use std::path::Path;

/// Every metrics row of `iterations` iterations, each value in its shortest exact form.
fn rows(name: &str, trainer: &mut dyn Trainer, iterations: usize) -> Vec<String> {
    (0..iterations)
        .map(|i| {
            let row = trainer.iterate().expect("iterate");
            let cells: Vec<String> = row.0.iter().map(|(k, v)| format!("{k}={v:?}")).collect();
            format!("{name} {i}: {}", cells.join(" "))
        })
        .collect()
}

fn record() -> Vec<String> {
    set_kernel_path(KernelPath::Reproducible);
    let mut out = Vec::new();
    let mut ppo = Ppo::new("CartPole-v1", PpoConfig::default(), 7, 2_048).expect("ppo");
    out.extend(rows("ppo", &mut ppo, 4));

    let tmp = tempfile::tempdir().expect("tmp");
    let demos = tmp.path().join("demos.npz");
    let expert = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../experts/CartPole-v1");
    pipeline::record_demos(&expert, 4, 0, false, &demos, false).expect("demos");
    let d = pipeline::load_demos_for(&demos, "CartPole-v1").expect("load");
    let cfg = GailConfig {
        disc: DiscKind::Attention,
        history: DEFAULT_HISTORY,
        ..GailConfig::default()
    };
    let mut gail = Gail::new("CartPole-v1", &d, cfg, 7, 1_024).expect("gail");
    out.extend(rows("gail-1", &mut gail, 3));

    let sac_cfg = SacConfig {
        learning_starts: 200,
        steps_per_iteration: 100,
        hidden: vec![64, 64],
        batch_size: 64,
        ..SacConfig::default()
    };
    let mut sac = Sac::new("LunarLanderContinuous-v3", sac_cfg, 7).expect("sac");
    out.extend(rows("sac", &mut sac, 4));
    out
}

#[test]
fn seeded_runs_reproduce_the_recorded_numbers_bit_for_bit() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/golden/reproducible.txt");
    let got = record();
    println!(
        "{}",
        imitate::nn::ComputeInfo::current().expect("cpu").summary()
    );
    if std::env::var_os("IMITATE_BLESS").is_some() {
        std::fs::write(&path, got.join("\n") + "\n").expect("write golden");
        return;
    }
    let text = std::fs::read_to_string(&path).expect("golden file");
    let want: Vec<&str> = text.lines().filter(|l| !l.is_empty()).collect();
    assert_eq!(want.len(), got.len(), "rows recorded vs run");
    for (w, g) in want.iter().zip(&got) {
        assert_eq!(*w, g, "this CPU's numbers differ from the recorded ones");
    }
}
