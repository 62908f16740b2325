//! `imitate reproduce`: the paper's Figures 6, 7 and 8 over several seeds, in parallel, resumable,
//! into a results directory ([`crate::layout`]).
//!
//! A run whose `policy.json` exists is finished and never recomputed; one with only a
//! checkpoint is resumed; so `reproduce` can be re-run until everything is done.

use crate::layout::{
    commit, demos_path, run_dir, unavailable, Budget, Budgets, Figure, RunKey, RUN_COMMIT,
};
use crate::pipeline::{self, OutputMode, TrainConfig};
use crate::{Error, Result};
use imitate::imitation::Method;
use std::collections::VecDeque;
use std::path::Path;
use std::sync::Mutex;
use std::time::Instant;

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
    let cfg = TrainConfig {
        method: key.method,
        env_id: key.task.clone(),
        demos: demos_path(out, &key.task),
        seed: key.seed,
        total_steps: steps,
        eval_episodes: b.eval_episodes,
        checkpoint_every: 10,
        bc: key.method.bc_config(),
        gail: key.method.gail_config(b.preset.config()),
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
