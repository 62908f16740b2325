//! `imitate report`: tables with bootstrap confidence intervals and IQMs, the paper's claims
//! with verdicts, `runs.csv`, and plots, rebuilt from the finished runs of a results directory.

use crate::pipeline::{read_curve, FINAL_EVAL_SEED};
use crate::plot::{self, Band, Bar};
use crate::reproduce::{demos_path, Budgets, Figure, RunKey};
use crate::{Error, Result};
use imitate::eval;
use imitate::imitation::Demonstrations;
use imitate::imitation::Method;
use imitate::policy::PolicyMeta;
use imitate::stats::{bootstrap_ci, bootstrap_diff_ci, iqm, mean};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

const RESAMPLES: usize = 10_000;
const CURVE_POINTS: usize = 40;

/// One finished run.
#[derive(Debug, Clone)]
pub struct RunResult {
    /// Which run.
    pub key: RunKey,
    /// `full` or `quick`.
    pub budget: String,
    /// Environment steps used.
    pub env_steps: u64,
    /// Mean evaluation return.
    pub eval_return: f64,
    /// Normalized evaluation score.
    pub score: f64,
    /// Wall-clock seconds.
    pub wall_seconds: f64,
    /// The commit the run was made at (its `COMMIT` file), `unrecorded` where it has none.
    pub commit: String,
    /// Its directory.
    pub dir: PathBuf,
}

/// Expert and random returns of a task.
#[derive(Debug, Clone, Copy)]
pub struct Scale {
    /// The demonstrations' mean return.
    pub expert: f64,
    /// The uniform random policy's mean return (100 episodes).
    pub random: f64,
}

impl Scale {
    fn norm(&self, r: f64) -> f64 {
        eval::normalized_score(r, self.expert, self.random)
    }
}

fn scan(out: &Path) -> Result<(Vec<RunResult>, BTreeMap<String, Scale>)> {
    let mut runs = Vec::new();
    let mut scales = BTreeMap::new();
    let root = out.join("runs");
    let list = |p: &Path| -> Vec<PathBuf> {
        let mut v: Vec<PathBuf> = std::fs::read_dir(p)
            .map(|it| {
                it.filter_map(|e| e.ok().map(|e| e.path()))
                    .filter(|p| p.is_dir())
                    .collect()
            })
            .unwrap_or_default();
        v.sort();
        v
    };
    for task_dir in list(&root) {
        let task = task_dir
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let random =
            eval::random_baseline(&task, 100, FINAL_EVAL_SEED, &out.join("cache"))?.mean_return;
        // The expert's return as every run of the task recorded it (from the demonstrations).
        let expert = match expert_return_of(&task_dir)? {
            Some(e) => e,
            None => {
                Demonstrations::load(&demos_path(out, &task), Some(&task))?
                    .meta
                    .expert_return
            }
        };
        let scale = Scale { expert, random };
        scales.insert(task.clone(), scale);
        for method_dir in list(&task_dir) {
            let mname = method_dir
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default();
            let Some(method) = Method::from_name(&mname) else {
                continue;
            };
            for run_dir in list(&method_dir) {
                let meta_path = run_dir.join(imitate::policy::POLICY_META);
                if !meta_path.exists() {
                    continue; // unfinished
                }
                let name = run_dir
                    .file_name()
                    .map(|n| n.to_string_lossy().into_owned())
                    .unwrap_or_default();
                let Some((budget, seed)) = name.split_once("-seed") else {
                    continue;
                };
                let seed: u64 = seed.parse().map_err(|_| {
                    Error::bad_file(&run_dir, "run directory name must end in -seed<k>")
                })?;
                let meta: PolicyMeta = imitate::io::read_json(&meta_path)?;
                let r = meta
                    .eval_return
                    .ok_or_else(|| Error::bad_file(&meta_path, "field `eval_return` is empty"))?;
                runs.push(RunResult {
                    key: RunKey {
                        task: task.clone(),
                        method,
                        seed,
                    },
                    budget: budget.to_string(),
                    env_steps: meta.env_steps,
                    eval_return: r,
                    score: scale.norm(r),
                    wall_seconds: meta.wall_seconds,
                    commit: std::fs::read_to_string(run_dir.join(RUN_COMMIT))
                        .map(|c| c.trim().to_string())
                        .ok()
                        .filter(|c| !c.is_empty())
                        .unwrap_or_else(|| "unrecorded".into()),
                    dir: run_dir.clone(),
                });
            }
        }
    }
    Ok((runs, scales))
}

/// The `expert_return` in the first finished run's `policy.json` below a task directory.
fn expert_return_of(task_dir: &Path) -> Result<Option<f64>> {
    for m in std::fs::read_dir(task_dir)
        .map_err(|e| Error::io(task_dir, e))?
        .flatten()
    {
        for r in std::fs::read_dir(m.path()).into_iter().flatten().flatten() {
            let p = r.path().join(imitate::policy::POLICY_META);
            if p.exists() {
                let meta: PolicyMeta = imitate::io::read_json(&p)?;
                if meta.expert_return.is_some() {
                    return Ok(meta.expert_return);
                }
            }
        }
    }
    Ok(None)
}

/// Values of `column` at evenly spaced steps (the last logged value at or before each), one
/// vector per run, plus the grid.
fn curves(
    runs: &[&RunResult],
    column: &str,
    transform: &dyn Fn(f64) -> f64,
) -> (Vec<f64>, Vec<Vec<f64>>) {
    let per_run: Vec<Vec<(f64, f64)>> = runs
        .iter()
        .map(|r| read_curve(&r.dir.join(crate::run::METRICS), column).unwrap_or_default())
        .collect();
    let max_x = per_run
        .iter()
        .filter_map(|c| c.last().map(|p| p.0))
        .fold(0.0f64, f64::max);
    let grid: Vec<f64> = (1..=CURVE_POINTS)
        .map(|i| max_x * i as f64 / CURVE_POINTS as f64)
        .collect();
    let values = per_run
        .iter()
        .filter(|c| !c.is_empty())
        .map(|c| {
            grid.iter()
                .map(|&x| {
                    let v = c
                        .iter()
                        .take_while(|p| p.0 <= x)
                        .last()
                        .map_or(c[0].1, |p| p.1);
                    transform(v)
                })
                .collect()
        })
        .collect();
    (grid, values)
}

/// Per run, the mean normalized training return over the first quarter of the budget.
fn early_training(runs: &[&RunResult], scale: Scale) -> Vec<f64> {
    let (_, vals) = curves(runs, "ep_return_mean", &|v| scale.norm(v));
    vals.iter().map(|v| mean(&v[..CURVE_POINTS / 4])).collect()
}

fn band(label: &str, grid: &[f64], values: &[Vec<f64>]) -> Band {
    let points = grid
        .iter()
        .enumerate()
        .map(|(i, &x)| {
            let col: Vec<f64> = values.iter().map(|v| v[i]).collect();
            let (lo, hi) = bootstrap_ci(&col, mean, 1000, 0.05, i as u64);
            (x, mean(&col), lo, hi)
        })
        .collect();
    Band {
        label: label.to_string(),
        points,
    }
}

fn fmt_ci(xs: &[f64], seed: u64) -> String {
    if xs.is_empty() {
        return "-".into();
    }
    let (lo, hi) = bootstrap_ci(xs, mean, RESAMPLES, 0.05, seed);
    format!(
        "{:.3} [{:.3}, {:.3}] IQM {:.3} (n={})",
        mean(xs),
        lo,
        hi,
        iqm(xs),
        xs.len()
    )
}

/// A verdict on a "higher is better" comparison `a - b`.
fn verdict_better(a: &[f64], b: &[f64], what: &str, seed: u64) -> String {
    if a.len() < 2 || b.len() < 2 {
        return format!("inconclusive: {what}: fewer than 2 seeds each");
    }
    let (lo, hi) = bootstrap_diff_ci(a, b, RESAMPLES, 0.05, seed);
    let d = mean(a) - mean(b);
    let v = if lo > 0.0 {
        "held"
    } else if hi < 0.0 {
        "did not hold (the opposite is significant)"
    } else {
        "inconclusive at this budget"
    };
    format!("{v}: {what}: difference {d:+.3}, 95% CI [{lo:+.3}, {hi:+.3}]")
}

/// What [`report`] wrote.
#[derive(Debug, Clone)]
pub struct ReportSummary {
    /// `REPORT.md`.
    pub report: PathBuf,
    /// `runs.csv`.
    pub csv: PathBuf,
    /// The plots.
    pub plots: Vec<PathBuf>,
    /// Runs found.
    pub runs: usize,
}

/// The file in a run's directory that names the commit it was made at.
pub const RUN_COMMIT: &str = "COMMIT";

/// The repository's commit now (`git rev-parse --short HEAD`), `unknown` outside a repository.
pub fn commit() -> String {
    std::process::Command::new("git")
        .args(["rev-parse", "--short", "HEAD"])
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_else(|| "unknown".into())
}

/// Rebuilds `REPORT.md`, `runs.csv` and the plots of `out` from its finished runs. `commands`
/// are the `imitate reproduce` commands that made them, one a line, oldest first.
pub fn report(out: &Path, budgets: &Budgets, commands: &str) -> Result<ReportSummary> {
    let (all, scales) = scan(out)?;
    let command = commands
        .lines()
        .map(str::trim)
        .filter(|c| !c.is_empty())
        .map(|c| format!("`{c}`"))
        .collect::<Vec<_>>()
        .join(", then ");
    if all.is_empty() {
        return Err(Error::Config(format!(
            "{} holds no finished run",
            out.join("runs").display()
        )));
    }
    // Report the full budget where any full run exists, else the quick one.
    let budget = if all.iter().any(|r| r.budget == "full") {
        "full"
    } else {
        "quick"
    };
    let runs: Vec<&RunResult> = all.iter().filter(|r| r.budget == budget).collect();
    let sel = |task: &str, m: Method| -> Vec<&RunResult> {
        runs.iter()
            .copied()
            .filter(|r| r.key.task == task && r.key.method == m)
            .collect()
    };
    let scores =
        |task: &str, m: Method| -> Vec<f64> { sel(task, m).iter().map(|r| r.score).collect() };
    let commit = commit();

    // runs.csv
    let mut csv = String::from(
        "task,method,seed,budget,env_steps,eval_return,normalized_score,wall_seconds,commit\n",
    );
    for r in &all {
        let _ = writeln!(
            csv,
            "{},{},{},{},{},{},{},{},{}",
            r.key.task,
            r.key.method.name(),
            r.key.seed,
            r.budget,
            r.env_steps,
            r.eval_return,
            r.score,
            r.wall_seconds,
            r.commit
        );
    }
    let csv_path = out.join("runs.csv");
    imitate::io::write_atomic(&csv_path, csv.as_bytes())?;

    let mut md = String::new();
    let _ = writeln!(
        md,
        "# Reproduction of the paper's Figures 6, 7 and 8, and a check of its mid-range step\n"
    );
    let _ = writeln!(
        md,
        "Made by {command} (rebuild with `imitate report {}`); report built at commit `{commit}`, \
         each run's commit in `runs.csv`; `{budget}` budget. \
         Scores are normalized: expert = 1, uniform random policy = 0, from the final evaluation \
         (greedy actions, seeds 10000+k). Each cell: mean [95% percentile-bootstrap CI over seeds, \
         {RESAMPLES} resamples] and the interquartile mean. Raw numbers: `runs.csv`.\n",
        out.display()
    );
    if budget == "quick" {
        let _ = writeln!(
            md,
            "**Quick budget: a smoke test of the pipeline, not a test of the paper's claims.**\n"
        );
    }
    let _ = writeln!(md, "## Tasks\n\n| task | expert return | random return | env steps per run | skipped |\n|---|---|---|---|---|");
    for (task, b) in &budgets.tasks {
        let steps = if budget == "full" { b.full } else { b.quick };
        match (
            scales.get(task),
            crate::reproduce::unavailable(task, budgets),
        ) {
            (Some(s), _) => {
                let _ = writeln!(
                    md,
                    "| {task} | {:.1} | {:.1} | {steps} | |",
                    s.expert, s.random
                );
            }
            (None, why) => {
                let why = why.unwrap_or_else(|| "not run".into());
                let _ = writeln!(md, "| {task} | - | - | {steps} | {why} |");
            }
        }
    }
    let mut plots = Vec::new();
    for fig in Figure::ALL {
        let _ = writeln!(md, "\n## {}\n", fig.name());
        let tasks: Vec<&str> = fig
            .tasks()
            .iter()
            .copied()
            .filter(|t| scales.contains_key(*t))
            .collect();
        if tasks.is_empty() {
            let _ = writeln!(md, "No task of this figure could run here (see Tasks).");
            continue;
        }
        let _ = write!(md, "| method |");
        for t in &tasks {
            let _ = write!(md, " {t} |");
        }
        let _ = writeln!(md, "\n|---|{}", "---|".repeat(tasks.len()));
        let mut bars = Vec::new();
        for (mi, &m) in fig.methods().iter().enumerate() {
            let _ = write!(md, "| {} |", m.name());
            for (ti, t) in tasks.iter().enumerate() {
                let s = scores(t, m);
                let _ = write!(md, " {} |", fmt_ci(&s, (mi * 31 + ti) as u64));
                if !s.is_empty() {
                    let (lo, hi) = bootstrap_ci(&s, mean, RESAMPLES, 0.05, (mi * 31 + ti) as u64);
                    bars.push(Bar {
                        group: t.to_string(),
                        label: m.name().into(),
                        value: mean(&s),
                        lo,
                        hi,
                    });
                }
            }
            let _ = writeln!(md);
        }
        let _ = writeln!(
            md,
            "\nRaw evaluation returns by seed, env steps, wall time:\n"
        );
        for t in &tasks {
            for &m in fig.methods() {
                let rs = sel(t, m);
                if rs.is_empty() {
                    continue;
                }
                let rets: Vec<String> =
                    rs.iter().map(|r| format!("{:.1}", r.eval_return)).collect();
                let wall: f64 = rs.iter().map(|r| r.wall_seconds).sum::<f64>() / rs.len() as f64;
                let _ = writeln!(
                    md,
                    "- {t} / {}: [{}]; {} steps; {:.0} s per run",
                    m.name(),
                    rets.join(", "),
                    rs[0].env_steps,
                    wall
                );
            }
        }
        let stem = out.join(format!("{}_scores", fig.name()));
        plot::bars(
            &stem,
            &format!("{}: final normalized scores (mean, 95% CI)", fig.name()),
            "normalized score",
            &bars,
        )?;
        plots.push(stem.with_extension("png"));
        for t in &tasks {
            let s = scales[*t];
            let mut bands = Vec::new();
            for &m in fig.methods().iter().filter(|&&m| m != Method::Bc) {
                let rs = sel(t, m);
                if rs.is_empty() {
                    continue;
                }
                let (grid, vals) = curves(&rs, "ep_return_mean", &|v| s.norm(v));
                bands.push(band(m.name(), &grid, &vals));
            }
            let stem = out.join(format!("{}_{t}_curves", fig.name()));
            plot::band_curves(
                &stem,
                &format!("{}: {t}", fig.name()),
                "environment steps",
                "normalized training return",
                &bands,
            )?;
            plots.push(stem.with_extension("png"));
        }
    }
    // Diagnostics of the gradient claim: per-iteration gradient norms and discriminator accuracy.
    // The hyperparameters every GAIL run of a task used (the same for all its methods but the
    // discriminator and normalization), so that untuned settings are visible next to the numbers.
    let _ = writeln!(md, "\n## GAIL settings\n");
    for t in scales.keys() {
        let Some(r) = runs
            .iter()
            .find(|r| &r.key.task == t && r.key.method != Method::Bc)
        else {
            continue;
        };
        let cfg: serde_json::Value = imitate::io::read_json(&r.dir.join(crate::run::CONFIG))?;
        let g = &cfg["gail"];
        let p = &g["ppo"];
        let _ = writeln!(
            md,
            "- {t}: PPO preset `{}` ({} envs x {} steps, {} epochs, minibatch {}, gamma {}, lambda {}); \
             discriminator hidden {}, lr {}, {} minibatch step(s) of {}+{} pairs per iteration, replay capacity {}; \
             attention window {} (GAIL-1, GAIL-norm); the discriminator settings are GAIL's defaults, not tuned for this task",
            p["preset"].as_str().unwrap_or("?"),
            p["n_envs"],
            p["n_steps"],
            p["n_epochs"],
            p["minibatch_size"],
            p["gamma"],
            p["gae_lambda"],
            g["disc_hidden"],
            g["disc_lr"],
            g["disc_updates"],
            g["disc_batch_size"],
            g["disc_batch_size"],
            g["replay_capacity"],
            imitate::imitation::gail::DEFAULT_HISTORY,
        );
    }

    let _ = writeln!(md, "\n## Gradients and the discriminator\n");
    for t in scales.keys() {
        for (col, what) in [
            ("grad_norm_actor", "policy gradient norm"),
            ("grad_norm_disc", "discriminator gradient norm"),
            (
                "disc_acc_expert",
                "discriminator accuracy on expert samples",
            ),
        ] {
            let mut bands = Vec::new();
            for m in Method::ALL.into_iter().filter(|&m| m != Method::Bc) {
                let rs = sel(t, m);
                if rs.is_empty() {
                    continue;
                }
                let (grid, vals) = curves(&rs, col, &|v| v);
                bands.push(band(m.name(), &grid, &vals));
            }
            if bands.is_empty() {
                continue;
            }
            let stem = out.join(format!("diag_{t}_{col}"));
            plot::band_curves(
                &stem,
                &format!("{t}: {what}"),
                "environment steps",
                what,
                &bands,
            )?;
            let _ = writeln!(
                md,
                "- `{}`",
                stem.with_extension("png")
                    .file_name()
                    .map(|n| n.to_string_lossy().into_owned())
                    .unwrap_or_default()
            );
            plots.push(stem.with_extension("png"));
        }
    }

    // The paper's claims.
    let _ = writeln!(md, "\n## The paper's claims\n");
    let missing = |t: &str| !scales.contains_key(t);
    let claim = |md: &mut String, text: &str, verdict: String| {
        let _ = writeln!(md, "- *{text}*: {verdict}");
    };
    for (i, t) in ["HalfCheetah-v5", "Humanoid-v5"].iter().enumerate() {
        let v = if missing(t) {
            format!("inconclusive: {t} was not run here")
        } else {
            verdict_better(
                &scores(t, Method::GailNorm),
                &scores(t, Method::Gail),
                "GAIL-norm minus GAIL, final score",
                100 + i as u64,
            )
        };
        claim(&mut md, &format!("GAIL-norm beats GAIL on {t} (Fig. 7)"), v);
    }
    let v = if missing("CartPole-v1") {
        "inconclusive: CartPole-v1 was not run here".to_string()
    } else {
        let (a, b) = (
            scores("CartPole-v1", Method::GailNorm),
            scores("CartPole-v1", Method::Gail),
        );
        if a.len() < 2 || b.len() < 2 {
            "inconclusive: fewer than 2 seeds each".into()
        } else {
            let (lo, hi) = bootstrap_diff_ci(&a, &b, RESAMPLES, 0.05, 200);
            let d = mean(&a) - mean(&b);
            let v = if lo > 0.0 {
                "did not hold (GAIL-norm is better)"
            } else {
                "held"
            };
            format!("{v}: GAIL-norm minus GAIL {d:+.3}, 95% CI [{lo:+.3}, {hi:+.3}]")
        }
    };
    claim(&mut md, "No gain from GAIL-norm on CartPole (Fig. 7)", v);
    let t = "LunarLander-v3";
    if missing(t) {
        claim(
            &mut md,
            "GAIL-norm better from early training and more stable on LunarLander (Fig. 6)",
            format!("inconclusive: {t} was not run here"),
        );
    } else {
        let s = scales[t];
        let early = |m: Method| early_training(&sel(t, m), s);
        let wobble = |m: Method| -> Vec<f64> {
            let rs = sel(t, m);
            let (_, vals) = curves(&rs, "ep_return_mean", &|v| s.norm(v));
            vals.iter()
                .map(|v| {
                    let h = &v[CURVE_POINTS / 2..];
                    let mu = mean(h);
                    (h.iter().map(|x| (x - mu).powi(2)).sum::<f64>() / h.len() as f64).sqrt()
                })
                .collect()
        };
        claim(
            &mut md,
            "GAIL-norm better than GAIL on LunarLander at the end of training (Fig. 6)",
            verdict_better(
                &scores(t, Method::GailNorm),
                &scores(t, Method::Gail),
                "GAIL-norm minus GAIL, final score",
                299,
            ),
        );
        claim(
            &mut md,
            "GAIL-norm better from early training on LunarLander (Fig. 6)",
            verdict_better(
                &early(Method::GailNorm),
                &early(Method::Gail),
                "mean normalized training return over the first quarter of the budget",
                300,
            ),
        );
        let neg = |v: Vec<f64>| v.into_iter().map(|x| -x).collect::<Vec<_>>();
        claim(
            &mut md,
            "GAIL-norm more stable on LunarLander (Fig. 6)",
            verdict_better(&neg(wobble(Method::GailNorm)), &neg(wobble(Method::Gail)), "minus the std of the normalized training return over the second half (higher = steadier)", 301),
        );
    }
    for (i, t) in ["HalfCheetah-v5", "Humanoid-v5"].iter().enumerate() {
        for (j, m) in [Method::Gail1, Method::Gail2].into_iter().enumerate() {
            let v = if missing(t) {
                format!("inconclusive: {t} was not run here")
            } else {
                verdict_better(
                    &scores(t, m),
                    &scores(t, Method::Gail),
                    &format!("{} minus GAIL, final score", m.name()),
                    400 + (i * 2 + j) as u64,
                )
            };
            claim(
                &mut md,
                &format!("{} alone improves on GAIL on {t} (Fig. 8)", m.name()),
                v,
            );
        }
    }
    // Not the paper's: does GAIL-norm fail because of its mid-range step, and how does it
    // compare with the learner's usual observation normalization?
    let _ = writeln!(
        md,
        "\n## Beyond the paper: normalization\n\n\
         `gail-norm-robust` is GAIL-norm without Eqs. 4-5 (the division by the mid-range \
         (min + max) / 2): attention and the residual robust z-score only. `gail-obsnorm` is \
         plain GAIL whose PPO learner normalizes the policy's and value function's inputs with \
         running statistics (SB3's `VecNormalize`); its discriminator sees raw states.\n"
    );
    for (i, t) in Figure::Normalization.tasks().iter().enumerate() {
        if missing(t) {
            continue;
        }
        if !scores(t, Method::GailObsNorm).is_empty() {
            claim(
                &mut md,
                &format!("gail-obsnorm beats GAIL on {t}"),
                verdict_better(
                    &scores(t, Method::GailObsNorm),
                    &scores(t, Method::Gail),
                    "gail-obsnorm minus GAIL, final score",
                    540 + i as u64,
                ),
            );
            claim(
                &mut md,
                &format!("GAIL-norm beats gail-obsnorm on {t}"),
                verdict_better(
                    &scores(t, Method::GailNorm),
                    &scores(t, Method::GailObsNorm),
                    "GAIL-norm minus gail-obsnorm, final score",
                    560 + i as u64,
                ),
            );
        }
        if scores(t, Method::GailNormRobust).is_empty() {
            continue;
        }
        if *t == "LunarLander-v3" {
            claim(
                &mut md,
                &format!("gail-norm-robust better than GAIL from early training on {t}"),
                verdict_better(
                    &early_training(&sel(t, Method::GailNormRobust), scales[*t]),
                    &early_training(&sel(t, Method::Gail), scales[*t]),
                    "mean normalized training return over the first quarter of the budget",
                    520,
                ),
            );
        }
        for (j, (other, name)) in [
            (Method::Gail, "GAIL"),
            (Method::GailNorm, "GAIL-norm"),
            (Method::GailObsNorm, "gail-obsnorm"),
        ]
        .into_iter()
        .enumerate()
        .filter(|(_, (m, _))| !scores(t, *m).is_empty())
        {
            claim(
                &mut md,
                &format!("gail-norm-robust beats {name} on {t}"),
                verdict_better(
                    &scores(t, Method::GailNormRobust),
                    &scores(t, other),
                    &format!("gail-norm-robust minus {name}, final score"),
                    500 + (i * 3 + j) as u64,
                ),
            );
        }
    }
    let _ = writeln!(md, "\n## Plots\n");
    for p in &plots {
        let name = p
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let _ = writeln!(md, "- [{name}]({name}) (and `.svg`)");
    }
    let report_path = out.join("REPORT.md");
    imitate::io::write_atomic(&report_path, md.as_bytes())?;
    Ok(ReportSummary {
        report: report_path,
        csv: csv_path,
        plots,
        runs: all.len(),
    })
}
