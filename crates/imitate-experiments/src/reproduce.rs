//! `imitate reproduce`: the paper's Figures 6, 7 and 8 over several seeds, under the paper's
//! settings and/or the tuned baseline ([`Baseline`]), in parallel, resumable, into a results
//! directory ([`crate::layout`]).
//!
//! A run whose `policy.json` holds its final evaluation is finished and never recomputed; one
//! with a checkpoint is resumed (one whose training had finished only evaluates); so `reproduce` can be re-run until everything is done.

use crate::layout::{
    commit, demos_path, ensure_demos, run_dir, unavailable, Baseline, Budget, Budgets, Figure,
    RunKey, TaskBudget, RUN_COMMIT,
};
use crate::pipeline::{self, OutputMode, TrainConfig};
use crate::{Error, Result};
use imitate::imitation::Method;
use imitate::limits::Count;
use imitate::policy::PolicyMeta;
use std::path::Path;
use std::sync::Mutex;
use std::time::Instant;

/// What `reproduce` reports as it goes.
#[derive(Debug, Clone)]
pub enum Event {
    /// A task that cannot run here, or a run that another process is running, and why.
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

/// Seeds per method and task a reproduction may run (`--seeds`).
pub const SEEDS: Count = Count::new(1, 1_000);
/// Runs a reproduction may run side by side (`--jobs`), each with its own thread.
pub const JOBS: Count = Count::new(1, 1_024);

/// Refuses a number of seeds outside [`SEEDS`] or of parallel jobs outside [`JOBS`], naming
/// the flag (checked before the results directory is locked or created).
pub fn check_counts(seeds: u64, jobs: usize) -> Result<()> {
    SEEDS.check("--seeds", seeds)?;
    JOBS.check_usize("--jobs", jobs)
}

/// What a reproduction runs: its figures, under which baselines, with how many seeds (in
/// [`SEEDS`]), at which budget.
#[derive(Debug, Clone)]
pub struct Scope<'a> {
    /// The figures.
    pub figures: &'a [Figure],
    /// The discriminator settings, each a run of every figure.
    pub baselines: &'a [Baseline],
    /// Seeds per method and task.
    pub seeds: u64,
    /// The budget.
    pub budget: Budget,
    /// Only these tasks of the figures (empty: all of them).
    pub tasks: &'a [String],
    /// Only these methods of the figures (empty: all of them).
    pub methods: &'a [Method],
}

impl Scope<'_> {
    /// Refuses a task or method of [`Scope::tasks`] and [`Scope::methods`] that none of the
    /// figures has, naming those they have.
    pub fn check_selection(&self) -> Result<()> {
        let names = |v: Vec<String>| {
            let mut v = v;
            v.sort();
            v.dedup();
            v.join(", ")
        };
        let all_tasks: Vec<String> = self
            .figures
            .iter()
            .flat_map(|f| f.tasks().iter().map(|t| t.to_string()))
            .collect();
        if let Some(t) = self.tasks.iter().find(|t| !all_tasks.contains(t)) {
            return Err(Error::Config(format!(
                "--tasks: {t} is not a task of the figures asked for ({})",
                names(all_tasks)
            )));
        }
        let all_methods: Vec<Method> = self
            .figures
            .iter()
            .flat_map(|f| f.methods().iter().copied())
            .collect();
        if let Some(m) = self.methods.iter().find(|m| !all_methods.contains(m)) {
            return Err(Error::Config(format!(
                "--methods: {m} is not a method of the figures asked for ({})",
                names(all_methods.iter().map(|m| m.to_string()).collect())
            )));
        }
        Ok(())
    }

    fn selects(&self, task: &str, method: Method) -> bool {
        (self.tasks.is_empty() || self.tasks.iter().any(|t| t == task))
            && (self.methods.is_empty() || self.methods.contains(&method))
    }
}

/// Runs (or resumes) every run of `scope`, `jobs` (in [`JOBS`]) at a time, into `out`.
pub fn reproduce(
    scope: &Scope<'_>,
    jobs: usize,
    out: &Path,
    budgets: &Budgets,
    on_event: &(dyn Fn(Event) + Sync),
) -> Result<()> {
    check_counts(scope.seeds, jobs)?;
    let budget = scope.budget;
    let plan = prepare(scope, out, budgets, on_event)?;
    let commit = commit();
    let done = plan.total - plan.todo.len();
    let pool = Pool {
        queue: Mutex::new(plan.todo.into()),
        progress: Mutex::new(Progress {
            done,
            running: 0,
            durations: Vec::new(),
        }),
        first_error: Mutex::new(None),
        total: plan.total,
        jobs: jobs.max(1),
    };
    std::thread::scope(|scope| {
        for _ in 0..pool.jobs {
            scope.spawn(|| {
                pool.work(
                    &|key| run_one(key, budget, out, &budgets.tasks[&key.task], &commit),
                    on_event,
                )
            });
        }
    });
    match pool.first_error.into_inner() {
        Ok(Some(e)) => Err(e),
        _ => Ok(()),
    }
}

/// The runs of a reproduction: how many, and those not finished yet.
#[derive(Debug, Clone)]
pub struct Plan {
    /// Runs of the plan, finished ones included.
    pub total: usize,
    /// Runs still to do (new or resumed), sorted.
    pub todo: Vec<RunKey>,
}

/// Plans the runs of `scope`, creates `out` and records the demonstrations they need, refuses
/// a finished run trained with other settings than planned ([`check_finished`]), and reports
/// ([`Event::Planned`]) which runs are finished and which are to do; an executor then runs the
/// latter with [`run_one`] (here: [`reproduce`]'s threads; elsewhere: one process per run,
/// `imitate reproduce-run`).
pub fn prepare(
    scope: &Scope<'_>,
    out: &Path,
    budgets: &Budgets,
    on_event: &(dyn Fn(Event) + Sync),
) -> Result<Plan> {
    SEEDS.check("--seeds", scope.seeds)?;
    scope.check_selection()?;
    let budget = scope.budget;
    let keys = plan(scope, budgets, on_event);
    std::fs::create_dir_all(out).map_err(|e| Error::io(out, e))?;
    record_missing_demos(&keys, out, budgets)?;
    let (done, todo): (Vec<RunKey>, Vec<RunKey>) =
        keys.iter().cloned().partition(|k| finished(out, k, budget));
    for k in &done {
        let planned = run_config(k, budget, out, &budgets.tasks[&k.task])?;
        check_finished(&k.label(), &run_dir(out, k, budget), &planned)?;
    }
    on_event(Event::Planned {
        done: keys.len() - todo.len(),
        todo: todo.len(),
    });
    Ok(Plan {
        total: keys.len(),
        todo,
    })
}

/// Whether `key`'s run is finished: its policy is saved with its final evaluation (it is saved
/// before the evaluation runs, so a run stopped during it is resumed, not counted).
pub fn finished(out: &Path, key: &RunKey, budget: Budget) -> bool {
    finished_dir(&run_dir(out, key, budget))
}

/// Whether the run in `dir` is finished (see [`finished`]).
pub fn finished_dir(dir: &Path) -> bool {
    let meta = dir.join(imitate::policy::POLICY_META);
    imitate::io::read_json::<PolicyMeta>(&meta).is_ok_and(|m| m.eval_return.is_some())
}

/// Estimated seconds until `left` runs are done, `parallel` at a time, each taking the mean of
/// `durations` (0 before any finished).
pub fn eta_seconds(durations: &[f64], left: usize, parallel: usize) -> f64 {
    if durations.is_empty() {
        return 0.0;
    }
    let per_run = durations.iter().sum::<f64>() / durations.len() as f64;
    per_run * left as f64 / parallel.max(1) as f64
}

/// Every run of `scope`, sorted and without repeats; tasks that cannot run here, and those
/// with no tuned settings under the tuned baseline, are reported (once) and left out.
fn plan(scope: &Scope<'_>, budgets: &Budgets, on_event: &(dyn Fn(Event) + Sync)) -> Vec<RunKey> {
    let mut keys = Vec::new();
    let mut skipped = std::collections::BTreeSet::new();
    let mut skip = |task: &str, why: String| {
        if skipped.insert((task.to_string(), why.clone())) {
            on_event(Event::Skipped(task.to_string(), why));
        }
    };
    for &baseline in scope.baselines {
        let under = |why: &str| format!("under the {} baseline: {why}", baseline.name());
        for fig in scope.figures {
            for task in fig.tasks() {
                if !fig.methods().iter().any(|&m| scope.selects(task, m)) {
                    continue;
                }
                if let Some(why) = unavailable(task, budgets) {
                    skip(task, why);
                    continue;
                }
                if let Some(why) = baseline.skips_task(task) {
                    skip(task, under(&why));
                    continue;
                }
                for &method in fig.methods() {
                    if !scope.selects(task, method) {
                        continue;
                    }
                    match baseline.skips_method(method) {
                        // BC is the same run under both: not a skip worth reporting.
                        Some(_) if !method.is_adversarial() => continue,
                        Some(why) => {
                            skip(&format!("{method} on {task}"), under(why));
                            continue;
                        }
                        None => {}
                    }
                    keys.extend((0..scope.seeds).map(|seed| RunKey {
                        task: task.to_string(),
                        method,
                        seed,
                        baseline,
                    }));
                }
            }
        }
    }
    keys.sort();
    keys.dedup();
    keys
}

/// The demonstrations of each task of `keys` (50 episodes of its committed expert, seed 0),
/// where they are not recorded yet.
fn record_missing_demos(keys: &[RunKey], out: &Path, budgets: &Budgets) -> Result<()> {
    let tasks: std::collections::BTreeSet<&String> = keys.iter().map(|k| &k.task).collect();
    for task in tasks {
        ensure_demos(out, task, &budgets.tasks[task].expert)?;
    }
    Ok(())
}

/// The runs still to do and how far they are, shared by the worker threads.
struct Pool {
    queue: Mutex<std::collections::VecDeque<RunKey>>,
    progress: Mutex<Progress>,
    first_error: Mutex<Option<Error>>,
    total: usize,
    jobs: usize,
}

/// Runs finished and running, and how long each finished one took.
struct Progress {
    done: usize,
    running: usize,
    durations: Vec<f64>,
}

impl Pool {
    /// One worker: takes runs from the queue until it is empty or some run failed.
    fn work(&self, run: &dyn Fn(&RunKey) -> Result<()>, on_event: &(dyn Fn(Event) + Sync)) {
        loop {
            if self.first_error.lock().map(|e| e.is_some()).unwrap_or(true) {
                return;
            }
            let Some(key) = self.queue.lock().ok().and_then(|mut q| q.pop_front()) else {
                return;
            };
            if let Ok(mut p) = self.progress.lock() {
                p.running += 1;
            }
            let t = Instant::now();
            if let Err(e) = run(&key) {
                if let Ok(mut slot) = self.first_error.lock() {
                    slot.get_or_insert(of_run(&key.label(), e));
                }
                return;
            }
            self.finished(key, t.elapsed().as_secs_f64(), on_event);
        }
    }

    /// Records that `key` finished after `secs` and reports it with an estimate of the rest.
    fn finished(&self, key: RunKey, secs: f64, on_event: &(dyn Fn(Event) + Sync)) {
        let remaining = self.queue.lock().map(|q| q.len()).unwrap_or(0);
        if let Ok(mut p) = self.progress.lock() {
            p.done += 1;
            p.running -= 1;
            p.durations.push(secs);
            let eta = eta_seconds(&p.durations, remaining + p.running, self.jobs);
            on_event(Event::Finished {
                key,
                done: p.done,
                total: self.total,
                running: p.running,
                eta_seconds: eta,
            });
        }
    }
}

/// Runs (or resumes from its checkpoint) the run `key` at `budget` into its directory in `out`,
/// with its task's budget `b`, and records `commit` as the commit that made it. Its
/// demonstrations must be recorded ([`prepare`]); the run's own lock (`RUN/.lock`) refuses a
/// second process on the same run.
pub fn run_one(
    key: &RunKey,
    budget: Budget,
    out: &Path,
    b: &TaskBudget,
    commit: &str,
) -> Result<()> {
    let cfg = run_config(key, budget, out, b)?;
    train_resumably(cfg, &run_dir(out, key, budget), commit)
}

/// The configuration of the run `key` at `budget`, with its task's budget `b` and the
/// demonstrations in `out`.
pub fn run_config(key: &RunKey, budget: Budget, out: &Path, b: &TaskBudget) -> Result<TrainConfig> {
    Ok(TrainConfig {
        method: key.method,
        env_id: key.task.clone(),
        demos: demos_path(out, &key.task),
        seed: key.seed,
        total_steps: b.steps(budget),
        eval_episodes: b.eval_episodes,
        checkpoint_every: 10,
        bc: key.method.bc_config(),
        gail: key
            .baseline
            .gail_config(&key.task, key.method, b.preset.config())?,
        divergence: Default::default(),
        dagger: None,
        dac: None,
        sqil: None,
        expert: None,
        imitate_version: imitate::VERSION.into(),
    })
}

/// `e`, the failure of the run `name`, naming the run; a stop on request stays one (the CLI
/// exits with its status, and the request stops the other runs going as well).
pub fn of_run(name: &str, e: Error) -> Error {
    match e {
        Error::Interrupted { at, checkpoint } => Error::Interrupted {
            at: format!("{name}, {at}"),
            checkpoint,
        },
        e => Error::InRun {
            run: name.into(),
            source: Box::new(e),
        },
    }
}

/// Refuses the finished run `name` saved in `dir` if it was trained with other settings than
/// `planned` (a default changed since, see [`settings_difference`]), which a report would
/// otherwise average with the runs made now.
pub fn check_finished(name: &str, dir: &Path, planned: &TrainConfig) -> Result<()> {
    match settings_difference(dir, planned)? {
        None => Ok(()),
        Some(d) => Err(Error::Config(format!(
            "{name}: the finished run in {} was trained with other settings than planned \
             ({d}); move it away to run it afresh with them",
            dir.display()
        ))),
    }
}

/// Trains `cfg` into `dir`: resumed from its checkpoint if it has one (BC keeps none), else
/// afresh; then records the commit that made the run (for `runs.csv`; a resumed run: the
/// commit that finished it). A run to resume must have been started with `cfg`'s settings
/// (all but its evaluation, checkpoint pace, divergence bounds, version and file paths): a
/// resumed run keeps its saved configuration, so one begun under other settings would
/// otherwise be finished under them and reported beside runs of the planned ones.
pub fn train_resumably(cfg: TrainConfig, dir: &Path, commit: &str) -> Result<()> {
    let resume = dir.join(crate::run::CHECKPOINT).exists() && cfg.method != Method::Bc;
    if resume {
        if let Some(d) = settings_difference(dir, &cfg)? {
            return Err(Error::Config(format!(
                "the run in {} was begun with other settings than planned ({d}); move it \
                 away to run it afresh, or finish it as it is with `imitate train --resume`",
                dir.display()
            )));
        }
    }
    let mode = OutputMode {
        force: !resume,
        resume,
    };
    pipeline::train_imitation(cfg, dir, mode, &mut |_| {})?;
    imitate::io::write_atomic(&dir.join(RUN_COMMIT), format!("{commit}\n").as_bytes())
}

/// The first setting (a dotted path, with both values) in which the run saved in `dir` differs
/// from `planned`, if any.
pub fn settings_difference(dir: &Path, planned: &TrainConfig) -> Result<Option<String>> {
    let saved: TrainConfig = crate::run::read_config(dir)?;
    Ok(first_difference(
        &settings(&saved)?,
        &settings(planned)?,
        "",
    ))
}

/// What a run's training depends on, as JSON: `cfg` without its evaluation, checkpoint pace,
/// divergence bounds and version, and without the paths of its demonstrations and expert:
/// where they lie is not a setting (a Ray task's are absolute, a results directory may be
/// copied elsewhere), and the report checks each run's demonstrations by their return.
fn settings(cfg: &TrainConfig) -> Result<serde_json::Value> {
    let mut v = serde_json::to_value(cfg).map_err(|e| Error::Config(e.to_string()))?;
    if let Some(m) = v.as_object_mut() {
        for key in [
            "eval_episodes",
            "checkpoint_every",
            "divergence",
            "imitate_version",
            "demos",
            "expert",
        ] {
            m.remove(key);
        }
        // Runs made before the GAIL variants had names saved each as `gail`; a variant is its
        // adversarial settings alone ([`Method::gail_config`]), and those are compared.
        if cfg.method.gail_config(Default::default()).is_some() {
            m.insert("method".into(), Method::Gail.name().into());
        }
    }
    Ok(v)
}

/// The first field (dotted path below `at`) where `saved` and `planned` differ, with both
/// values.
fn first_difference(
    saved: &serde_json::Value,
    planned: &serde_json::Value,
    at: &str,
) -> Option<String> {
    use serde_json::Value;
    match (saved, planned) {
        (Value::Object(a), Value::Object(b)) => {
            let keys: std::collections::BTreeSet<&String> = a.keys().chain(b.keys()).collect();
            keys.into_iter().find_map(|k| {
                let path = if at.is_empty() {
                    k.clone()
                } else {
                    format!("{at}.{k}")
                };
                let (x, y) = (
                    a.get(k).unwrap_or(&Value::Null),
                    b.get(k).unwrap_or(&Value::Null),
                );
                first_difference(x, y, &path)
            })
        }
        (a, b) if a == b => None,
        (a, b) => Some(format!("{at}: {a} in the run, {b} planned")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use imitate::rl::PpoConfig;

    fn planned(method: Method) -> TrainConfig {
        let demos = Path::new("results/demos/CartPole-v1.npz").to_path_buf();
        TrainConfig::for_method(method, "CartPole-v1", demos, 0, 1024, PpoConfig::default())
    }

    /// Saves `cfg` as a run's `config.json` in `dir`, as a file written before the methods had
    /// names would have it (`algo`, every GAIL variant `gail`) if `legacy`.
    fn save(dir: &Path, cfg: &TrainConfig, legacy: bool) -> Result<()> {
        let mut v = serde_json::to_value(cfg).map_err(|e| Error::Config(e.to_string()))?;
        if let (true, Some(m)) = (legacy, v.as_object_mut()) {
            m.remove("method");
            m.insert("algo".into(), "gail".into());
        }
        imitate::io::write_atomic(&dir.join(crate::run::CONFIG), v.to_string().as_bytes())?;
        Ok(())
    }

    #[test]
    fn a_gail_variant_saved_as_gail_matches_its_own_settings_only() -> Result<()> {
        let tmp = tempfile::tempdir().map_err(|e| Error::io("tempdir", e))?;
        save(tmp.path(), &planned(Method::Gail1), true)?;
        assert_eq!(
            settings_difference(tmp.path(), &planned(Method::Gail1))?,
            None
        );
        let d = settings_difference(tmp.path(), &planned(Method::Gail))?.unwrap_or_default();
        assert!(d.starts_with("gail.disc: \"attention\" in the run"), "{d}");
        let d = settings_difference(tmp.path(), &planned(Method::GailNorm))?.unwrap_or_default();
        assert!(d.starts_with("gail.state_norm.mode: "), "{d}");
        save(tmp.path(), &planned(Method::Bc), false)?;
        let d = settings_difference(tmp.path(), &planned(Method::Gail))?.unwrap_or_default();
        assert!(d.starts_with("bc: "), "BC is not a GAIL variant: {d}");
        Ok(())
    }

    #[test]
    fn a_run_failure_names_the_run_and_a_stop_stays_one() {
        let name = "CartPole-v1 gail seed 1 (paper baseline)";
        let stop = Error::Interrupted {
            at: "iteration 3".into(),
            checkpoint: true,
        };
        match of_run(name, stop) {
            Error::Interrupted { at, checkpoint } => {
                assert_eq!(at, format!("{name}, iteration 3"));
                assert!(checkpoint);
            }
            e => panic!("not a stop: {e}"),
        }
        let other = of_run(name, Error::Config("bad".into())).to_string();
        assert_eq!(other, format!("{name}: invalid configuration: bad"));
    }

    #[test]
    fn where_the_demonstrations_and_expert_lie_is_not_a_setting() -> Result<()> {
        let tmp = tempfile::tempdir().map_err(|e| Error::io("tempdir", e))?;
        let saved = planned(Method::Gail);
        save(tmp.path(), &saved, false)?;
        let moved = TrainConfig {
            demos: "/elsewhere/demos/CartPole-v1.npz".into(),
            expert: Some("/elsewhere/experts/CartPole-v1".into()),
            eval_episodes: saved.eval_episodes + 1,
            ..saved.clone()
        };
        assert_eq!(settings_difference(tmp.path(), &moved)?, None);
        let other = TrainConfig { seed: 1, ..saved };
        let d = settings_difference(tmp.path(), &other)?.unwrap_or_default();
        assert_eq!(d, "seed: 0 in the run, 1 planned");
        Ok(())
    }
}
