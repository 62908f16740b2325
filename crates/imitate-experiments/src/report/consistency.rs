//! Whether a finished run's files agree with each other, so that the report never builds on a
//! corrupted run: `metrics.csv` counts its iterations (BC: epochs) 1, 2, 3, ... (two runs
//! written into one directory interleave their rows: 1, 1, 2, 2, ...); an adversarial run's
//! `env_steps` grow by its configuration's steps per iteration and end where `policy.json` says;
//! and `config.json`, `policy.json` and the run's place in the results directory name the same
//! task, kind of method and seed.

use super::Method;
use crate::layout::RunKey;
use crate::run::{CONFIG, METRICS};
use imitate::policy::PolicyMeta;
use serde::Deserialize;
use std::path::Path;

/// The fields of a run's `config.json` ([`crate::pipeline::TrainConfig`]) checked here, read
/// leniently: runs made by earlier versions have other fields (and `algo` for `method`).
#[derive(Debug, Deserialize)]
struct ConfigView {
    env_id: String,
    seed: u64,
    #[serde(alias = "algo")]
    method: String,
    #[serde(default)]
    gail: Option<GailView>,
}

/// Of [`imitate::imitation::gail::GailConfig`].
#[derive(Debug, Deserialize)]
struct GailView {
    ppo: PpoView,
}

/// Of [`imitate::rl::PpoConfig`]: the environment steps of one iteration.
#[derive(Debug, Deserialize)]
struct PpoView {
    n_envs: u64,
    n_steps: u64,
}

/// What disagrees in the finished run in `dir` (`key`, its `policy.json` read as `meta`), one
/// sentence each; empty where nothing does.
pub fn problems(dir: &Path, key: &RunKey, meta: &PolicyMeta) -> Vec<String> {
    let config = match imitate::io::read_json::<ConfigView>(&dir.join(CONFIG)) {
        Ok(c) => c,
        Err(e) => return vec![format!("cannot read its configuration: {e}")],
    };
    let mut out = identity(&config, key, meta);
    match read_counters(&dir.join(METRICS), key.method) {
        Ok(rows) => out.extend(metrics(&rows, &config, key.method, meta)),
        Err(e) => out.push(e),
    }
    out
}

/// Task, kind of method and seed: of the directory, `config.json` and `policy.json`.
fn identity(config: &ConfigView, key: &RunKey, meta: &PolicyMeta) -> Vec<String> {
    let mut out = Vec::new();
    if config.env_id != key.task || meta.env_id != key.task {
        out.push(format!(
            "{CONFIG} names env `{}` and policy.json `{}`, but the run is filed under `{}`",
            config.env_id, meta.env_id, key.task
        ));
    }
    let adversarial = Method::from_name(&config.method).map(|m| m.is_adversarial());
    if adversarial != Some(key.method.is_adversarial()) {
        out.push(format!(
            "{CONFIG} names method `{}`, but the run is filed under `{}`",
            config.method,
            key.method.name()
        ));
    }
    if config.seed != key.seed || meta.seed != key.seed {
        out.push(format!(
            "{CONFIG} names seed {} and policy.json seed {}, but the directory seed {}",
            config.seed, meta.seed, key.seed
        ));
    }
    out
}

/// Each row's counter (`iteration`, BC's `epoch`) and `env_steps` (0 for BC).
fn read_counters(path: &Path, method: Method) -> Result<Vec<(f64, f64)>, String> {
    let bad = |e: csv::Error| format!("cannot read {METRICS}: {e}");
    let mut r = csv::ReaderBuilder::new()
        .flexible(true)
        .from_path(path)
        .map_err(bad)?;
    let header = r.headers().map_err(bad)?.clone();
    let col = |name: &str| header.iter().position(|h| h == name);
    let counter = if method.is_adversarial() {
        "iteration"
    } else {
        "epoch"
    };
    let ci = col(counter).ok_or_else(|| format!("{METRICS} has no column `{counter}`"))?;
    let si = col("env_steps");
    let cell = |rec: &csv::StringRecord, i: usize| {
        rec.get(i)
            .and_then(|c| c.parse::<f64>().ok())
            .unwrap_or(f64::NAN)
    };
    r.records()
        .map(|rec| {
            let rec = rec.map_err(bad)?;
            Ok((cell(&rec, ci), si.map_or(0.0, |i| cell(&rec, i))))
        })
        .collect()
}

/// The counters must run 1, 2, 3, ...; an adversarial run's `env_steps` must be its
/// configuration's steps per iteration times the iteration, the last as `policy.json` says.
fn metrics(
    rows: &[(f64, f64)],
    config: &ConfigView,
    method: Method,
    meta: &PolicyMeta,
) -> Vec<String> {
    let mut out = Vec::new();
    let counter = if method.is_adversarial() {
        "iteration"
    } else {
        "epoch"
    };
    if rows.is_empty() {
        return vec![format!("{METRICS} has no rows")];
    }
    if let Some((i, (c, _))) = (1..).zip(rows).find(|&(i, (c, _))| *c != i as f64) {
        out.push(format!(
            "{METRICS} row {i} has {counter} {c} where {i} belongs: duplicate or non-increasing \
             {counter}s (the rows of two runs interleaved?)"
        ));
    }
    if !method.is_adversarial() {
        return out;
    }
    let per = match &config.gail {
        Some(g) => g.ppo.n_envs * g.ppo.n_steps,
        None => rows[0].1 as u64,
    };
    if let Some((i, (_, s))) = (1..).zip(rows).find(|&(i, (_, s))| *s != (i * per) as f64) {
        out.push(format!(
            "{METRICS} row {i} has env_steps {s}, but {CONFIG} takes {per} steps per iteration, \
             so {}: metrics of another configuration?",
            i * per
        ));
    }
    let last = rows[rows.len() - 1].1;
    if last != meta.env_steps as f64 {
        out.push(format!(
            "{METRICS} ends at env_steps {last}, but policy.json says {}",
            meta.env_steps
        ));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn config(seed: u64) -> ConfigView {
        ConfigView {
            env_id: "CartPole-v1".into(),
            seed,
            method: "gail".into(),
            gail: Some(GailView {
                ppo: PpoView {
                    n_envs: 8,
                    n_steps: 32,
                },
            }),
        }
    }

    fn meta(env_steps: u64) -> PolicyMeta {
        let text = format!(
            r#"{{"env_id": "CartPole-v1", "spec": {{"obs_dim": 4, "action_space": {{"type": "discrete", "n": 2}},
                         "hidden": [64, 64], "activation": "tanh"}},
                "algo": "gail", "seed": 0, "env_steps": {env_steps}, "wall_seconds": 1.0,
                "imitate_version": "0.1.0"}}"#
        );
        serde_json::from_str(&text).unwrap_or_else(|e| panic!("policy.json of the test: {e}"))
    }

    #[test]
    fn consistent_metrics_pass_and_interleaved_or_foreign_ones_are_named() {
        let rows: Vec<(f64, f64)> = (1..=3).map(|i| (i as f64, (i * 256) as f64)).collect();
        assert!(metrics(&rows, &config(0), Method::Gail, &meta(768)).is_empty());
        let interleaved = [(1.0, 256.0), (1.0, 256.0), (2.0, 512.0), (2.0, 512.0)];
        let p = metrics(&interleaved, &config(0), Method::Gail, &meta(512));
        assert!(
            p.len() == 2 && p[0].contains("row 2 has iteration 1"),
            "{p:?}"
        );
        let foreign: Vec<(f64, f64)> = (1..=3).map(|i| (i as f64, (i * 100) as f64)).collect();
        let p = metrics(&foreign, &config(0), Method::Gail, &meta(300));
        assert!(
            p.len() == 1 && p[0].contains("256 steps per iteration"),
            "{p:?}"
        );
        let p = metrics(&rows, &config(0), Method::Gail, &meta(1024));
        assert!(
            p.len() == 1 && p[0].contains("policy.json says 1024"),
            "{p:?}"
        );
        let bc = [(1.0, 0.0), (2.0, 0.0), (2.0, 0.0)];
        let p = metrics(&bc, &config(0), Method::Bc, &meta(0));
        assert!(p.len() == 1 && p[0].contains("epoch 2 where 3"), "{p:?}");
    }

    #[test]
    fn a_configuration_of_another_seed_task_or_kind_is_named() {
        let key = RunKey {
            task: "CartPole-v1".into(),
            method: Method::GailNorm,
            seed: 0,
            baseline: crate::layout::Baseline::Paper,
        };
        assert!(
            identity(&config(0), &key, &meta(256)).is_empty(),
            "old `gail`"
        );
        let p = identity(&config(1), &key, &meta(256));
        assert!(p.len() == 1 && p[0].contains("seed 1"), "{p:?}");
        let bc = RunKey {
            method: Method::Bc,
            ..key.clone()
        };
        let p = identity(&config(0), &bc, &meta(256));
        assert!(p.len() == 1 && p[0].contains("filed under `bc`"), "{p:?}");
        let lunar = RunKey {
            task: "LunarLander-v3".into(),
            ..key
        };
        assert_eq!(identity(&config(0), &lunar, &meta(256)).len(), 1);
    }
}
