//! The CartPole learning checks of `tests/learning.rs` and `tests/method_learning.rs` over
//! several seeds: prints each seed's normalised score and the last metrics row's diagnostics, so
//! the tests' seeds and thresholds can be checked against more than one seed and CPU. The kernel
//! path follows `IMITATE_KERNELS` (the test suite's is `reproducible`).
//!
//! ```text
//! IMITATE_KERNELS=reproducible cargo run --release -p imitate-experiments --example cartpole_learning_seeds -- robust 0 1 2 3
//! ```
//! Methods: `ppo` (the expert test: 150k steps, return), any registry method (`bc`, `gail`,
//! `gail-1`, `gail-norm`, ...), and the ablations `zscore`, `robust`, `paper`,
//! `paper-whole-set`, `paper-no-residual`, `paper-disc-only` (adversarial: 200k steps, score).

use imitate::imitation::gail::GailConfig;
use imitate::imitation::residual_state_norm::{MidRange, NormInputs, NormMode, StateNormConfig};
use imitate::imitation::Method;
use imitate::rl::PpoConfig;
use imitate_experiments::pipeline::{self, ExpertConfig, OutputMode, TrainConfig};
use std::path::Path;

type Res<T> = Result<T, Box<dyn std::error::Error>>;

/// The ablations of the learning tests that are not registry methods (plain GAIL with one
/// normalization change each).
fn gail_variant(name: &str) -> Option<GailConfig> {
    let with = |state_norm| GailConfig {
        state_norm,
        ..GailConfig::default()
    };
    let norm = |mode| {
        with(StateNormConfig {
            mode,
            ..StateNormConfig::default()
        })
    };
    let paper = || StateNormConfig {
        mode: NormMode::Paper,
        ..StateNormConfig::default()
    };
    Some(match name {
        "zscore" => norm(NormMode::Zscore),
        "robust" => norm(NormMode::Robust),
        "paper" => norm(NormMode::Paper),
        "paper-whole-set" => with(StateNormConfig {
            midrange: MidRange::WholeSet,
            ..paper()
        }),
        "paper-no-residual" => with(StateNormConfig {
            residual: false,
            ..paper()
        }),
        "paper-disc-only" => with(StateNormConfig {
            inputs: NormInputs {
                policy: false,
                value: false,
                disc: true,
            },
            ..paper()
        }),
        _ => return None,
    })
}

/// The last row of `metrics.csv`, the diagnostics the tests read.
fn diagnostics(dir: &Path) -> Res<String> {
    let mut reader = csv::Reader::from_path(dir.join("metrics.csv"))?;
    let header = reader.headers()?.clone();
    let last = reader.records().last().ok_or("no metrics rows")??;
    let keep = [
        "entropy",
        "ep_length_mean",
        "norm_input_absmax",
        "norm_min_abs_midrange",
    ];
    Ok(header
        .iter()
        .zip(last.iter())
        .filter(|(h, _)| keep.contains(h))
        .map(|(h, v)| format!("{h}={v}"))
        .collect::<Vec<_>>()
        .join(" "))
}

fn main() -> Res<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let usage =
        "usage: cartpole_learning_seeds ppo|bc|gail|gail-1|zscore|robust|paper|gail-norm SEED...";
    let method = args.first().ok_or(usage)?;
    let tmp = tempfile::tempdir()?;
    let expert = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../experts/CartPole-v1");
    let demos = tmp.path().join("demos.npz");
    let d = pipeline::record_demos(&expert, 50, 0, false, &demos, false)?;
    let random = imitate::eval::evaluate_random("CartPole-v1", 100, 1)?;
    println!("{}", imitate::nn::ComputeInfo::current()?.summary());
    for s in &args[1..] {
        let seed: u64 = s.parse().map_err(|e| format!("SEED `{s}`: {e}"))?;
        let out = tmp.path().join(format!("{method}-{seed}"));
        if method == "ppo" {
            let cfg = ExpertConfig::ppo("CartPole-v1", seed, 150_000, PpoConfig::default());
            let o = pipeline::train_expert(cfg, &out, OutputMode::default(), &mut |_| {})?;
            println!("ppo seed {seed}: return {:.1}", o.eval.mean_return);
            continue;
        }
        let (id, bc, gail) = match (Method::from_name(method), gail_variant(method)) {
            (Some(m), _) => (m, m.bc_config(), m.gail_config(PpoConfig::default())),
            (None, Some(g)) => (Method::Gail, None, Some(g)),
            _ => return Err(usage.into()),
        };
        let cfg = TrainConfig {
            method: id,
            env_id: "CartPole-v1".into(),
            demos: demos.clone(),
            seed,
            total_steps: 200_000,
            eval_episodes: 100,
            checkpoint_every: 0,
            bc,
            gail,
            divergence: Default::default(),
            dagger: None,
            dac: None,
            sqil: None,
            expert: None,
            imitate_version: imitate::VERSION.into(),
        };
        let o = pipeline::train_imitation(cfg, &out, OutputMode::default(), &mut |_| {})?;
        let score = imitate::eval::normalized_score(
            o.eval.mean_return,
            d.meta.expert_return,
            random.mean_return,
        );
        println!(
            "{method} seed {seed}: score {score:.3} return {:.1} {}",
            o.eval.mean_return,
            diagnostics(&out)?
        );
    }
    Ok(())
}
