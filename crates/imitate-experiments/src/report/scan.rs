//! Reading a results directory: its finished runs, each task's expert and random returns, and
//! the budget the report covers.

use super::Method;
use crate::layout::RunKey;
use crate::layout::{demos_path, Baseline, Budget, RUN_COMMIT};
use crate::pipeline::evaluate::{random_zero, RANDOM_EPISODES};
use crate::{Error, Result};
use imitate::eval;
use imitate::imitation::Demonstrations;
use imitate::policy::{PolicyMeta, POLICY_META};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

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
    /// Normalized evaluation score, against the demonstrations the run trained on (its
    /// `policy.json`'s `expert_return`; the task's where it recorded none).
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
    /// The uniform random policy's mean return: the task's zero ([`random_zero`], over the
    /// fewest episodes it may rest on).
    pub random: f64,
}

impl Scale {
    /// `r` normalized: expert = 1, random = 0.
    pub fn norm(&self, r: f64) -> f64 {
        eval::normalized_score(r, self.expert, self.random)
    }
}

/// A finished run whose files disagree ([`super::consistency`]): left out of the report.
#[derive(Debug, Clone)]
pub struct Inconsistent {
    /// Its directory.
    pub dir: PathBuf,
    /// What disagrees, one sentence each.
    pub problems: Vec<String>,
}

/// What a results directory holds: every finished run, and the runs of the budget reported.
#[derive(Debug, Clone)]
pub struct Results {
    /// Every finished run whose files agree, by task, method and run directory name.
    pub all: Vec<RunResult>,
    /// The finished runs whose files disagree, left out of `all`.
    pub inconsistent: Vec<Inconsistent>,
    /// The scale of every task with a run directory.
    pub scales: BTreeMap<String, Scale>,
    /// The budget reported: the full one where any full run exists, else the quick one.
    pub budget: Budget,
    /// The baseline reported ([`Results::under`]; the paper's from [`Results::scan`]).
    pub baseline: Baseline,
}

impl Results {
    /// Reads the finished runs below `out/runs`, setting aside those whose files disagree; an
    /// error if no consistent one is left.
    pub fn scan(out: &Path) -> Result<Self> {
        let mut all = Vec::new();
        let mut inconsistent = Vec::new();
        let mut scales = BTreeMap::new();
        for task_dir in subdirs(&out.join("runs")) {
            let task = file_name(&task_dir);
            let scale = scale(out, &task, &task_dir)?;
            scales.insert(task.clone(), scale);
            for method_dir in subdirs(&task_dir) {
                let Some(method) = Method::from_name(&file_name(&method_dir)) else {
                    continue;
                };
                for run_dir in subdirs(&method_dir) {
                    match finished_run(&run_dir, &task, method, scale)? {
                        Some(Ok(run)) => all.push(run),
                        Some(Err(bad)) => inconsistent.push(bad),
                        None => {}
                    }
                }
            }
        }
        if all.is_empty() {
            let set_aside = match inconsistent.len() {
                0 => String::new(),
                n => format!(
                    " whose files agree ({n} inconsistent: {})",
                    describe(&inconsistent)
                ),
            };
            return Err(Error::Config(format!(
                "{} holds no finished run{set_aside}",
                out.join("runs").display()
            )));
        }
        let budget = if all.iter().any(|r| r.budget == Budget::Full.name()) {
            Budget::Full
        } else {
            Budget::Quick
        };
        Ok(Results {
            all,
            inconsistent,
            scales,
            budget,
            baseline: Baseline::Paper,
        })
    }

    /// The same runs, reported under `baseline`.
    pub fn under(&self, baseline: Baseline) -> Results {
        Results {
            baseline,
            ..self.clone()
        }
    }

    /// Whether any adversarial run was made under `baseline`.
    pub fn any_under(&self, baseline: Baseline) -> bool {
        self.all
            .iter()
            .any(|r| r.key.baseline == baseline && r.key.method.is_adversarial())
    }

    /// The runs of `task` and `m` at the reported budget and baseline (BC, the same under
    /// both, from the paper's).
    pub fn runs(&self, task: &str, m: Method) -> Vec<&RunResult> {
        let baseline = match m.is_adversarial() {
            true => self.baseline,
            false => Baseline::Paper,
        };
        self.all
            .iter()
            .filter(|r| {
                r.budget == self.budget.name()
                    && r.key.task == task
                    && r.key.method == m
                    && r.key.baseline == baseline
            })
            .collect()
    }

    /// Their normalized scores.
    pub fn scores(&self, task: &str, m: Method) -> Vec<f64> {
        self.runs(task, m).iter().map(|r| r.score).collect()
    }

    /// The tasks of `fig` that [`Results::has`].
    pub fn tasks_of(&self, fig: crate::layout::Figure) -> Vec<&'static str> {
        fig.tasks()
            .iter()
            .copied()
            .filter(|t| self.has(t))
            .collect()
    }

    /// Whether `task` has a run directory (under the tuned baseline: an adversarial run made
    /// under it).
    pub fn has(&self, task: &str) -> bool {
        self.scales.contains_key(task)
            && (self.baseline == Baseline::Paper
                || self.all.iter().any(|r| {
                    r.key.task == task
                        && r.key.baseline == self.baseline
                        && r.key.method.is_adversarial()
                }))
    }
}

/// `DIR: problem; problem`, for each run, separated by `, `.
fn describe(runs: &[Inconsistent]) -> String {
    runs.iter()
        .map(|r| format!("{}: {}", r.dir.display(), r.problems.join("; ")))
        .collect::<Vec<_>>()
        .join(", ")
}

/// The directories in `p`, sorted (none where `p` cannot be read).
fn subdirs(p: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(p)
        .map(|it| {
            it.filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| p.is_dir())
                .collect()
        })
        .unwrap_or_default();
    v.sort();
    v
}

fn file_name(p: &Path) -> String {
    p.file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default()
}

/// The scale of `task`: the expert's return as its runs recorded it (else from the
/// demonstrations) and the random policy's (cached in `out/cache`).
pub(crate) fn scale(out: &Path, task: &str, task_dir: &Path) -> Result<Scale> {
    let random = random_zero(task, RANDOM_EPISODES.min as usize, &out.join("cache"))?.mean_return;
    let expert = match expert_return_of(task_dir)? {
        Some(e) => e,
        None => {
            Demonstrations::load(&demos_path(out, task), Some(task))?
                .meta
                .expert_return
        }
    };
    Ok(Scale { expert, random })
}

/// The `expert_return` in the first finished run's `policy.json` below a task directory.
fn expert_return_of(task_dir: &Path) -> Result<Option<f64>> {
    for m in std::fs::read_dir(task_dir)
        .map_err(|e| Error::io(task_dir, e))?
        .flatten()
    {
        for r in std::fs::read_dir(m.path()).into_iter().flatten().flatten() {
            let p = r.path().join(POLICY_META);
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

/// The run in `run_dir` (`<budget>-seed<k>`, `tuned-<budget>-seed<k>` under the tuned
/// baseline), if it is finished: its result, or what disagrees in its files.
fn finished_run(
    run_dir: &Path,
    task: &str,
    method: Method,
    scale: Scale,
) -> Result<Option<std::result::Result<RunResult, Inconsistent>>> {
    let meta_path = run_dir.join(POLICY_META);
    if !meta_path.exists() {
        return Ok(None); // unfinished
    }
    let name = file_name(run_dir);
    let Some((budget, seed)) = name.split_once("-seed") else {
        return Ok(None);
    };
    let (baseline, budget) = match budget.strip_prefix("tuned-") {
        Some(b) => (Baseline::Tuned, b),
        None => (Baseline::Paper, budget),
    };
    let seed: u64 = seed
        .parse()
        .map_err(|_| Error::bad_file(run_dir, "run directory name must end in -seed<k>"))?;
    let meta: PolicyMeta = imitate::io::read_json(&meta_path)?;
    let key = RunKey {
        task: task.to_string(),
        method,
        seed,
        baseline,
    };
    let problems = super::consistency::problems(run_dir, &key, &meta);
    if !problems.is_empty() {
        return Ok(Some(Err(Inconsistent {
            dir: run_dir.to_path_buf(),
            problems,
        })));
    }
    let r = meta
        .eval_return
        .ok_or_else(|| Error::bad_file(&meta_path, "field `eval_return` is empty"))?;
    Ok(Some(Ok(RunResult {
        key,
        budget: budget.to_string(),
        env_steps: meta.env_steps,
        eval_return: r,
        // Against the demonstrations this run trained on, where it recorded them.
        score: Scale {
            expert: meta.expert_return.unwrap_or(scale.expert),
            ..scale
        }
        .norm(r),
        wall_seconds: meta.wall_seconds,
        commit: std::fs::read_to_string(run_dir.join(RUN_COMMIT))
            .map(|c| c.trim().to_string())
            .ok()
            .filter(|c| !c.is_empty())
            .unwrap_or_else(|| "unrecorded".into()),
        dir: run_dir.to_path_buf(),
    })))
}
