//! The GAIL settings section: the hyperparameters every GAIL run of a task used, read from its
//! `config.json`, so that untuned settings are visible next to the numbers.

use super::scan::Results;
use super::Method;
use crate::{Error, Result};
use serde::Deserialize;
use std::fmt::Write as _;
use std::path::Path;

/// The part of a GAIL run's `config.json` ([`crate::pipeline::TrainConfig`]) shown here; other
/// fields are ignored.
#[derive(Debug, Deserialize)]
struct RunConfig {
    gail: GailSettings,
}

/// Of [`imitate::imitation::gail::GailConfig`].
#[derive(Debug, Deserialize)]
struct GailSettings {
    ppo: PpoSettings,
    disc_hidden: Vec<usize>,
    disc_lr: f64,
    disc_batch_size: usize,
    disc_updates: usize,
    replay_capacity: usize,
}

/// Of [`imitate::rl::PpoConfig`].
#[derive(Debug, Deserialize)]
struct PpoSettings {
    preset: String,
    n_envs: usize,
    n_steps: usize,
    n_epochs: usize,
    minibatch_size: usize,
    gamma: f64,
    gae_lambda: f64,
}

impl RunConfig {
    fn read(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        serde_json::from_str(&text)
            .map_err(|e| Error::bad_file(path, format!("not a GAIL run's configuration: {e}")))
    }
}

/// A value as `config.json` writes it (`0.001`, `1e-6`, `[128]`).
fn json<T: serde::Serialize>(v: &T) -> String {
    serde_json::to_string(v).unwrap_or_default()
}

/// For each task, the settings of its first GAIL run (they are the same for all its methods but
/// the discriminator and normalization).
pub fn gail_settings(md: &mut String, results: &Results) -> Result<()> {
    let _ = writeln!(md, "\n## GAIL settings\n");
    for t in results.scales.keys() {
        let Some(r) = results.all.iter().find(|r| {
            r.budget == results.budget.name() && &r.key.task == t && r.key.method != Method::Bc
        }) else {
            continue;
        };
        let RunConfig { gail: g } = RunConfig::read(&r.dir.join(crate::run::CONFIG))?;
        let p = &g.ppo;
        let _ = writeln!(
            md,
            "- {t}: PPO preset `{}` ({} envs x {} steps, {} epochs, minibatch {}, gamma {}, lambda {}); \
             discriminator hidden {}, lr {}, {} minibatch step(s) of {}+{} pairs per iteration, replay capacity {}; \
             attention window {} (GAIL-1, GAIL-norm); the discriminator settings are GAIL's defaults, not tuned for this task",
            p.preset,
            p.n_envs,
            p.n_steps,
            p.n_epochs,
            p.minibatch_size,
            json(&p.gamma),
            json(&p.gae_lambda),
            json(&g.disc_hidden),
            json(&g.disc_lr),
            g.disc_updates,
            g.disc_batch_size,
            g.disc_batch_size,
            g.replay_capacity,
            imitate::imitation::gail::DEFAULT_HISTORY,
        );
    }
    Ok(())
}
