//! `imitate reproduce`: the paper's Figures 6, 7 and 8 over several seeds, in parallel, resumable,
//! into a results directory ([`crate::layout`]).
//!
//! A run whose `policy.json` exists is finished and never recomputed; one with only a
//! checkpoint is resumed; so `reproduce` can be re-run until everything is done.

use crate::layout::{commit, demos_path, unavailable, Budget, Budgets, RUN_COMMIT};
use crate::pipeline::{self, Algo, OutputMode, TrainConfig};
use crate::{Error, Result};
use imitate::imitation::bc::BcConfig;
use imitate::imitation::discriminator::DiscKind;
use imitate::imitation::gail::{GailConfig, DEFAULT_HISTORY};
use imitate::imitation::residual_state_norm::{NormMode, StateNormConfig};
use imitate::rl::PpoConfig;
use serde::{Deserialize, Serialize};
use std::collections::VecDeque;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::time::Instant;

/// A method of the paper's figures.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
pub enum Method {
    /// Behaviour cloning.
    Bc,
    /// Plain GAIL.
    Gail,
    /// GAIL-1: attention only.
    Gail1,
    /// GAIL-2: residual normalization only.
    Gail2,
    /// GAIL-norm: both.
    GailNorm,
    /// GAIL-norm without the mid-range step (Eqs. 4-5): attention and the residual robust
    /// z-score. Not in the paper (see [`Figure::Normalization`]).
    GailNormRobust,
    /// Plain GAIL whose PPO learner normalizes the policy's and value function's observations
    /// with running statistics (SB3's `VecNormalize`), the field's usual practice; the
    /// discriminator sees raw states. Not in the paper (see [`Figure::Normalization`]).
    GailObsNorm,
}

impl Method {
    /// Its name in paths, tables and plots.
    pub fn name(self) -> &'static str {
        match self {
            Method::Bc => "bc",
            Method::Gail => "gail",
            Method::Gail1 => "gail-1",
            Method::Gail2 => "gail-2",
            Method::GailNorm => "gail-norm",
            Method::GailNormRobust => "gail-norm-robust",
            Method::GailObsNorm => "gail-obsnorm",
        }
    }

    /// Every method, BC first.
    pub const ALL: [Method; 7] = [
        Method::Bc,
        Method::Gail,
        Method::Gail1,
        Method::Gail2,
        Method::GailNorm,
        Method::GailNormRobust,
        Method::GailObsNorm,
    ];

    /// Parses [`Method::name`].
    pub fn from_name(s: &str) -> Option<Self> {
        Method::ALL.into_iter().find(|m| m.name() == s)
    }

    fn gail(self, mut ppo: PpoConfig) -> Option<GailConfig> {
        // Every learner sees raw observations, as the paper's GAIL: normalization is the
        // method under test (GAIL-2, GAIL-norm, and the learner's own in GAIL-obsnorm), not part
        // of the baseline.
        ppo.normalize_obs = self == Method::GailObsNorm;
        let attention = GailConfig {
            disc: DiscKind::Attention,
            history: DEFAULT_HISTORY,
            ..GailConfig::default()
        };
        let g = match self {
            Method::Bc => return None,
            Method::Gail | Method::GailObsNorm => GailConfig::default(),
            Method::Gail1 => attention,
            Method::Gail2 => GailConfig {
                state_norm: StateNormConfig::paper(),
                ..GailConfig::default()
            },
            Method::GailNorm => GailConfig::gail_norm(),
            Method::GailNormRobust => {
                let g = GailConfig::gail_norm();
                GailConfig {
                    state_norm: StateNormConfig {
                        mode: NormMode::Robust,
                        ..g.state_norm
                    },
                    ..g
                }
            }
        };
        Some(GailConfig { ppo, ..g })
    }
}

/// A figure of the paper.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Figure {
    /// GAIL against GAIL-norm learning curves on LunarLander.
    Fig6,
    /// BC, GAIL and GAIL-norm on CartPole, HalfCheetah and Humanoid.
    Fig7,
    /// The ablation GAIL-1, GAIL-2 and the full model on the same tasks.
    Fig8,
    /// Not in the paper: which normalization helps GAIL, on every task: the paper's
    /// (GAIL-norm), the paper's without its mid-range step (which is what breaks it on CartPole;
    /// see the README), or the learner's running observation normalization.
    Normalization,
}

impl Figure {
    /// The paper's three figures and the normalization check.
    pub const ALL: [Figure; 4] = [
        Figure::Fig6,
        Figure::Fig7,
        Figure::Fig8,
        Figure::Normalization,
    ];

    /// `fig6`, `fig7`, `fig8`, `normalization`.
    pub fn name(self) -> &'static str {
        match self {
            Figure::Fig6 => "fig6",
            Figure::Fig7 => "fig7",
            Figure::Fig8 => "fig8",
            Figure::Normalization => "normalization",
        }
    }

    /// The tasks it covers.
    pub fn tasks(self) -> &'static [&'static str] {
        match self {
            Figure::Fig6 => &["LunarLander-v3"],
            Figure::Fig7 | Figure::Fig8 => &["CartPole-v1", "HalfCheetah-v5", "Humanoid-v5"],
            Figure::Normalization => &[
                "CartPole-v1",
                "LunarLander-v3",
                "HalfCheetah-v5",
                "Humanoid-v5",
            ],
        }
    }

    /// The methods it compares (GAIL appears in Fig. 8 as the reference of the ablation).
    pub fn methods(self) -> &'static [Method] {
        match self {
            Figure::Fig6 => &[Method::Gail, Method::GailNorm],
            Figure::Fig7 => &[Method::Bc, Method::Gail, Method::GailNorm],
            Figure::Fig8 => &[Method::Gail, Method::Gail1, Method::Gail2, Method::GailNorm],
            Figure::Normalization => &[
                Method::Gail,
                Method::GailNorm,
                Method::GailNormRobust,
                Method::GailObsNorm,
            ],
        }
    }
}

/// One run.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord)]
pub struct RunKey {
    /// Gymnasium id.
    pub task: String,
    /// Method.
    pub method: Method,
    /// Seed.
    pub seed: u64,
}

/// Where a run lives.
pub fn run_dir(out: &Path, key: &RunKey, budget: Budget) -> PathBuf {
    out.join("runs")
        .join(&key.task)
        .join(key.method.name())
        .join(format!("{}-seed{}", budget.name(), key.seed))
}

/// What `reproduce` reports as it goes.
#[derive(Debug, Clone)]
pub enum Event {
    /// A task cannot run here, and why.
    Skipped(String, String),
    /// The plan: runs already finished, and runs to do.
    Planned {
        /// Finished earlier.
        done: usize,
        /// To run (new or resumed).
        todo: usize,
    },
    /// A run finished (`done` of `total` now finished, `running` still going, an ETA).
    Finished {
        /// The run.
        key: RunKey,
        /// Runs finished so far, including earlier ones.
        done: usize,
        /// All runs of the plan.
        total: usize,
        /// Running now.
        running: usize,
        /// Estimated seconds until the plan is done.
        eta_seconds: f64,
    },
}

/// Runs (or resumes) every run of `figures` with `seeds` seeds, `jobs` at a time, into `out`.
pub fn reproduce(
    figures: &[Figure],
    seeds: u64,
    budget: Budget,
    jobs: usize,
    out: &Path,
    budgets: &Budgets,
    on_event: &(dyn Fn(Event) + Sync),
) -> Result<()> {
    let mut keys = Vec::new();
    for fig in figures {
        for task in fig.tasks() {
            if let Some(why) = unavailable(task, budgets) {
                on_event(Event::Skipped(task.to_string(), why));
                continue;
            }
            for &method in fig.methods() {
                for seed in 0..seeds {
                    keys.push(RunKey {
                        task: task.to_string(),
                        method,
                        seed,
                    });
                }
            }
        }
    }
    keys.sort();
    keys.dedup();
    std::fs::create_dir_all(out).map_err(|e| Error::io(out, e))?;
    // Demonstrations, once per task.
    for task in keys
        .iter()
        .map(|k| k.task.clone())
        .collect::<std::collections::BTreeSet<_>>()
    {
        let path = demos_path(out, &task);
        if !path.exists() {
            pipeline::record_demos(&budgets.tasks[&task].expert, 50, 0, false, &path, false)?;
        }
    }
    let finished = |k: &RunKey| {
        run_dir(out, k, budget)
            .join(imitate::policy::POLICY_META)
            .exists()
    };
    let total = keys.len();
    let todo: VecDeque<RunKey> = keys.iter().filter(|k| !finished(k)).cloned().collect();
    let done0 = total - todo.len();
    on_event(Event::Planned {
        done: done0,
        todo: todo.len(),
    });
    let queue = Mutex::new(todo);
    let state = Mutex::new((done0, 0usize, Vec::<f64>::new())); // done, running, durations
    let first_error: Mutex<Option<Error>> = Mutex::new(None);
    std::thread::scope(|scope| {
        for _ in 0..jobs.max(1) {
            scope.spawn(|| loop {
                if first_error.lock().map(|e| e.is_some()).unwrap_or(true) {
                    return;
                }
                let Some(key) = queue.lock().ok().and_then(|mut q| q.pop_front()) else {
                    return;
                };
                if let Ok(mut s) = state.lock() {
                    s.1 += 1;
                }
                let t = Instant::now();
                let result = run_one(&key, budget, out, budgets);
                let secs = t.elapsed().as_secs_f64();
                if let Err(e) = result {
                    if let Ok(mut slot) = first_error.lock() {
                        slot.get_or_insert(e);
                    }
                    return;
                }
                let remaining = queue.lock().map(|q| q.len()).unwrap_or(0);
                if let Ok(mut s) = state.lock() {
                    s.0 += 1;
                    s.1 -= 1;
                    s.2.push(secs);
                    let per_run = s.2.iter().sum::<f64>() / s.2.len() as f64;
                    let eta = per_run * (remaining + s.1) as f64 / jobs.max(1) as f64;
                    on_event(Event::Finished {
                        key: key.clone(),
                        done: s.0,
                        total,
                        running: s.1,
                        eta_seconds: eta,
                    });
                }
            });
        }
    });
    match first_error.into_inner() {
        Ok(Some(e)) => Err(e),
        _ => Ok(()),
    }
}

fn run_one(key: &RunKey, budget: Budget, out: &Path, budgets: &Budgets) -> Result<()> {
    let b = &budgets.tasks[&key.task];
    let dir = run_dir(out, key, budget);
    let steps = b.steps(budget);
    let ppo = PpoConfig::preset(&b.preset)?;
    let cfg = TrainConfig {
        algo: if key.method == Method::Bc {
            Algo::Bc
        } else {
            Algo::Gail
        },
        env_id: key.task.clone(),
        demos: demos_path(out, &key.task),
        seed: key.seed,
        total_steps: steps,
        eval_episodes: b.eval_episodes,
        checkpoint_every: 10,
        bc: (key.method == Method::Bc).then(BcConfig::default),
        gail: key.method.gail(ppo),
        imitate_version: imitate::VERSION.into(),
    };
    let resume = dir.join(crate::run::CHECKPOINT).exists() && key.method != Method::Bc;
    let mode = OutputMode {
        force: !resume,
        resume,
    };
    pipeline::train_imitation(cfg, &dir, mode, &mut |_| {})?;
    // The commit that made the run, for `runs.csv` (a resumed run: the commit that finished it).
    imitate::io::write_atomic(&dir.join(RUN_COMMIT), format!("{}\n", commit()).as_bytes())?;
    Ok(())
}
