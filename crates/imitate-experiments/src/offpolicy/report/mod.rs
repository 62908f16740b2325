//! The report of `imitate reproduce offpolicy`: per task, each method's final normalized score
//! (mean over seeds, 95% bootstrap interval), raw return, environment steps and hours, and its
//! training curve against environment steps and against hours on one core, as
//! `OUT/offpolicy/REPORT.md` and plots beside it. Hours are the run's CPU time
//! ([`crate::clocks`]; under `--threads 2`, both threads' work on the run), or its wall time for a run begun before
//! CPU time was logged, which the table marks. A run trained with other settings than the
//! reproduction plans ([`super::config`]) is left out of the table and curves, and named.

mod reevaluation_table;

use super::reevaluate;
use super::{run_dir, OffPolicyBudgets, OffPolicyKey, OffPolicyTask, METHODS};
use crate::clocks::{CPU_SECONDS, WALL_SECONDS};
use crate::layout::Budget;
use crate::plot::{band_curves, Band};
use crate::report::scan::scale;
use crate::report::Scale;
use crate::run::{CONFIG, METRICS};
use crate::{Error, Result};
use imitate::imitation::Method;
use imitate::policy::{PolicyMeta, POLICY_META};
use reevaluation_table::{reevaluation_in, reevaluation_table, Found};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// What [`report`] wrote.
#[derive(Debug, Clone)]
pub struct OffPolicyReport {
    /// `REPORT.md`.
    pub report: PathBuf,
    /// Finished runs reported.
    pub runs: usize,
}

/// A finished run: its final evaluation, budget and curve.
struct Finished {
    seed: u64,
    eval_return: f64,
    env_steps: u64,
    /// Its training time in seconds: CPU time, or wall time where `wall`.
    seconds: f64,
    /// Whether `seconds` (and its curve's) are wall-clock: a run begun before CPU time was
    /// logged.
    wall: bool,
    /// The mean return of the demonstrations it trained on (`policy.json`'s), which it is
    /// normalized against; the task's where not recorded.
    expert_return: Option<f64>,
    /// `(env_steps, seconds, return)` per metrics row that logged a return.
    curve: Vec<(f64, f64, f64)>,
    /// Its re-evaluation on disk: of its policy as it is now, of an earlier one, or none.
    reeval: Found,
}

impl Finished {
    /// The task's scale `s` with this run's own demonstrations as the expert's return.
    fn scale(&self, s: &Scale) -> Scale {
        Scale {
            expert: self.expert_return.unwrap_or(s.expert),
            random: s.random,
        }
    }
}

/// The return column of a method's `metrics.csv`: DAgger logs its learner's greedy return per
/// round, the reinforcement learners their recent training episodes' (BC has none).
fn return_column(method: Method) -> Option<&'static str> {
    match method {
        Method::Bc => None,
        Method::Dagger => Some("learner_return"),
        _ => Some("ep_return_mean"),
    }
}

/// The rows of `metrics.csv` in `dir` that logged `column`, as `(env_steps, seconds, value)`:
/// CPU seconds, or wall seconds where the run logged no CPU time.
fn curve(dir: &Path, column: &str) -> Result<Vec<(f64, f64, f64)>> {
    let path = dir.join(METRICS);
    let bad = |e: csv::Error| Error::bad_file(&path, e.to_string());
    let mut r = csv::Reader::from_path(&path).map_err(bad)?;
    let header = r.headers().map_err(bad)?.clone();
    let find = |name: &str| header.iter().position(|h| h == name);
    let col = |name: &str| {
        find(name).ok_or_else(|| Error::bad_file(&path, format!("no column `{name}`")))
    };
    let seconds = find(CPU_SECONDS).map_or_else(|| col(WALL_SECONDS), Ok)?;
    let (s, t, v) = (col("env_steps")?, seconds, col(column)?);
    let mut out = Vec::new();
    for rec in r.records() {
        let rec = rec.map_err(bad)?;
        let num = |i: usize| rec.get(i).and_then(|c| c.parse::<f64>().ok());
        if let (Some(s), Some(t), Some(v)) = (num(s), num(t), num(v)) {
            out.push((s, t, v));
        }
    }
    Ok(out)
}

/// The seeds with a run directory of `method` on `task` at `budget` under `out`, ascending.
pub(super) fn seeds_on_disk(out: &Path, task: &str, method: Method, budget: Budget) -> Vec<u64> {
    let dir = crate::layout::offpolicy_dir(out)
        .join(task)
        .join(method.name());
    let prefix = format!("{}-seed", budget.name());
    let mut seeds: Vec<u64> = std::fs::read_dir(&dir)
        .into_iter()
        .flatten()
        .flatten()
        .filter_map(|e| e.file_name().to_str()?.strip_prefix(&prefix)?.parse().ok())
        .collect();
    seeds.sort_unstable();
    seeds
}

/// An unfinished run (stopped or still training): its seed, the environment steps and the
/// recent training return of its last metrics row, and its curve so far.
struct Unfinished {
    seed: u64,
    env_steps: f64,
    recent_return: f64,
    /// `(env steps, seconds, recent training return)` per metrics row.
    curve: Vec<(f64, f64, f64)>,
}

impl Unfinished {
    /// Its curve as a line (no band), normalized by `s`; `x` environment steps (`hours` false)
    /// or hours.
    fn line(&self, s: &Scale, hours: bool) -> Vec<(f64, f64, f64, f64)> {
        self.curve
            .iter()
            .map(|&(steps, wall, ret)| {
                let x = if hours { wall / 3600.0 } else { steps };
                let y = s.norm(ret);
                (x, y, y, y)
            })
            .collect()
    }
}

/// The state of `key`'s run: finished, unfinished (metrics but no final evaluation), or
/// trained with other settings than planned (the first difference, as
/// [`crate::reproduce::settings_difference`] names it).
enum RunState {
    Finished(Finished),
    Unfinished(Unfinished),
    OtherSettings(String),
}

/// What `key`'s run directory holds, if anything; `t` is its task's plan.
fn run_state(
    out: &Path,
    key: &OffPolicyKey,
    t: &OffPolicyTask,
    budget: Budget,
) -> Result<Option<RunState>> {
    let dir = run_dir(out, key, budget);
    if dir.join(CONFIG).exists() {
        let planned = super::config(out, key, t, budget)?;
        if let Some(d) = crate::reproduce::settings_difference(&dir, &planned)? {
            return Ok(Some(RunState::OtherSettings(d)));
        }
    }
    if let Some(f) = finished(&dir, key)? {
        return Ok(Some(RunState::Finished(f)));
    }
    let Some(column) = return_column(key.method) else {
        return Ok(None);
    };
    if !dir.join(METRICS).exists() {
        return Ok(None);
    }
    let curve = curve(&dir, column)?;
    Ok(curve.last().copied().map(|(steps, _, ret)| {
        RunState::Unfinished(Unfinished {
            seed: key.seed,
            env_steps: steps,
            recent_return: ret,
            curve,
        })
    }))
}

/// The finished run of `key` in `dir`, if it is.
fn finished(dir: &Path, key: &OffPolicyKey) -> Result<Option<Finished>> {
    let Ok(meta) = imitate::io::read_json::<PolicyMeta>(&dir.join(POLICY_META)) else {
        return Ok(None);
    };
    let Some(eval_return) = meta.eval_return else {
        return Ok(None);
    };
    let curve = match return_column(key.method) {
        Some(c) => curve(dir, c)?,
        None => Vec::new(),
    };
    let reeval = reevaluation_in(dir, dir)?;
    Ok(Some(Finished {
        seed: key.seed,
        eval_return,
        env_steps: meta.env_steps,
        seconds: meta.cpu_seconds.unwrap_or(meta.wall_seconds),
        wall: meta.cpu_seconds.is_none(),
        expert_return: meta.expert_return,
        curve,
        reeval,
    }))
}

/// `mean [lo, hi]` over `xs`.
fn interval(xs: &[f64]) -> (f64, f64, f64) {
    let m = imitate::stats::mean(xs);
    let (lo, hi) = imitate::stats::bootstrap_ci(xs, imitate::stats::mean, 10_000, 0.05, 0);
    (m, lo, hi)
}

/// The band of `runs`' curves row by row (as many rows as the shortest run), normalized: the
/// mean at each row, between the seeds' minimum and maximum; `x` the mean over seeds of the
/// row's environment steps (`hours` false) or hours.
fn band(runs: &[Finished], s: &Scale, hours: bool) -> Vec<(f64, f64, f64, f64)> {
    let rows = runs.iter().map(|r| r.curve.len()).min().unwrap_or(0);
    (0..rows)
        .map(|i| {
            let x: Vec<f64> = runs
                .iter()
                .map(|r| {
                    if hours {
                        r.curve[i].1 / 3600.0
                    } else {
                        r.curve[i].0
                    }
                })
                .collect();
            let y: Vec<f64> = runs.iter().map(|r| r.scale(s).norm(r.curve[i].2)).collect();
            let lo = y.iter().copied().fold(f64::INFINITY, f64::min);
            let hi = y.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            (imitate::stats::mean(&x), imitate::stats::mean(&y), lo, hi)
        })
        .collect()
}

/// Writes `OUT/offpolicy/REPORT.md` and the plots from every finished run of the budgets
/// file's tasks at `budget` (whichever seeds are on disk); unfinished runs are named with
/// their progress.
pub fn report(out: &Path, budgets: &OffPolicyBudgets, budget: Budget) -> Result<OffPolicyReport> {
    let dir = crate::layout::offpolicy_dir(out);
    std::fs::create_dir_all(&dir).map_err(|e| Error::io(&dir, e))?;
    let mut md = String::new();
    let _ = writeln!(
        md,
        "# What imitates best per environment step and per hour (not the paper's)\n\n\
         Budget `{}`; 50 demonstrations of each committed expert; normalized so that the \
         demonstrations' return is 1 and a uniform random policy 0; 95% percentile-bootstrap \
         intervals over seeds. Hours are each run's CPU time, its cost on one core (under `--threads 2`, \
         both threads' work on the run); a row marked `wall` has runs begun before CPU time was logged, \
         whose hours are wall time, longer than their CPU time by however much they shared \
         the machine's cores with other runs. Curves: DAgger's learner after each round (greedy), the \
         reinforcement learners' recent training episodes; the band spans the seeds.\n",
        budget.name()
    );
    let mut count = 0;
    for task in budgets.tasks.keys() {
        let task = task.as_str();
        if !dir.join(task).is_dir() {
            let _ = writeln!(md, "## {task}\n\nNo run yet.\n");
            continue;
        }
        let s = scale(out, task, &dir.join(task))?;
        let (finished, unfinished, other) = task_runs(out, task, &budgets.tasks[task], budget)?;
        let _ = writeln!(
            md,
            "## {task}\n\nexpert (demonstrations) {:.1}, random {:.1}\n",
            s.expert, s.random
        );
        if let Some(line) = demonstration_sets(&finished) {
            let _ = writeln!(md, "{line}\n");
        }
        let _ = writeln!(
            md,
            "| method | seeds | normalized | 95% CI | per seed | return | env steps | hours | \
             env steps/s |\n|---|---|---|---|---|---|---|---|---|"
        );
        let (mut by_steps, mut by_hours) = (Vec::new(), Vec::new());
        // Methods without a curve (BC): a level line at the final score, drawn last.
        let mut levels = Vec::new();
        for (method, runs) in &finished {
            if runs.is_empty() {
                let _ = writeln!(md, "| {method} | none yet | | | | | | | |");
                continue;
            }
            count += runs.len();
            let final_score = table_row(&mut md, *method, runs, &s);
            let label = method.name().to_string();
            if runs.iter().all(|r| r.curve.is_empty()) {
                levels.push((label, final_score));
                continue;
            }
            by_steps.push(Band {
                label: label.clone(),
                points: band(runs, &s, false),
            });
            by_hours.push(Band {
                label,
                points: band(runs, &s, true),
            });
        }
        for (method, r) in &unfinished {
            let label = format!("{method} seed {} (unfinished)", r.seed);
            for (bands, hours) in [(&mut by_steps, false), (&mut by_hours, true)] {
                bands.push(Band {
                    label: label.clone(),
                    points: r.line(&s, hours),
                });
            }
        }
        for bands in [&mut by_steps, &mut by_hours] {
            let end = bands
                .iter()
                .flat_map(|b| b.points.iter().map(|p| p.0))
                .fold(1.0, f64::max);
            for (label, (m, lo, hi)) in &levels {
                let points = vec![(0.0, *m, *lo, *hi), (end, *m, *lo, *hi)];
                bands.push(Band {
                    label: label.clone(),
                    points,
                });
            }
        }
        md.push('\n');
        let t = &budgets.tasks[task];
        let expert = reevaluation_in(&reevaluate::expert_dir(out, task), &t.expert)?;
        reevaluation_table(&mut md, &finished, &expert, &s, t.eval_episodes);
        for (method, seed, d) in &other {
            let _ = writeln!(
                md,
                "Left out: {method} seed {seed}, trained with other settings than planned ({d}); \
                 not in the table or the plots. Move it away and rerun to make it with them.\n"
            );
        }
        for (method, r) in &unfinished {
            let _ = writeln!(
                md,
                "Unfinished (it resumes): {method} seed {} at {:.0} env steps, recent training return \
                 {:.1} ({:.3} normalized; not in the table; its curve so far is in the plots, \
                 labelled unfinished).\n",
                r.seed,
                r.env_steps,
                r.recent_return,
                s.norm(r.recent_return)
            );
        }
        let title = format!("{task}: normalized return");
        let stem = |what: &str| dir.join(format!("{task}_{what}"));
        band_curves(
            &stem("steps"),
            &title,
            "environment steps",
            "normalized",
            &by_steps,
        )?;
        band_curves(
            &stem("hours"),
            &title,
            "hours (one core)",
            "normalized",
            &by_hours,
        )?;
        let _ = writeln!(
            md,
            "![{task} by steps]({task}_steps.png) ![{task} by hours]({task}_hours.png)\n"
        );
    }
    let report = dir.join("REPORT.md");
    imitate::io::write_atomic(&report, md.as_bytes())?;
    Ok(OffPolicyReport {
        report,
        runs: count,
    })
}

/// Every method's finished runs of `task` at `budget` (in [`METHODS`]' order, seeds
/// ascending), the unfinished runs, and the runs trained with other settings than planned
/// (with the first difference).
type TaskRuns = (
    Vec<(Method, Vec<Finished>)>,
    Vec<(Method, Unfinished)>,
    Vec<(Method, u64, String)>,
);

fn task_runs(out: &Path, task: &str, t: &OffPolicyTask, budget: Budget) -> Result<TaskRuns> {
    let (mut finished, mut unfinished, mut other) = (Vec::new(), Vec::new(), Vec::new());
    for method in METHODS {
        let mut runs = Vec::new();
        for seed in seeds_on_disk(out, task, method, budget) {
            let key = OffPolicyKey {
                task: task.to_string(),
                method,
                seed,
            };
            match run_state(out, &key, t, budget)? {
                Some(RunState::Finished(f)) => runs.push(f),
                Some(RunState::Unfinished(r)) => unfinished.push((method, r)),
                Some(RunState::OtherSettings(d)) => other.push((method, seed, d)),
                None => {}
            }
        }
        finished.push((method, runs));
    }
    Ok((finished, unfinished, other))
}

/// A sentence naming the sets of demonstrations a task's finished runs were trained on, when
/// there is more than one (told apart by their mean return; each run is normalized against its
/// own), else `None`.
fn demonstration_sets(finished: &[(Method, Vec<Finished>)]) -> Option<String> {
    let mut sets: Vec<(f64, Vec<String>)> = Vec::new();
    for (method, runs) in finished {
        for r in runs {
            let Some(e) = r.expert_return else { continue };
            let who = format!("{method} seed {}", r.seed);
            match sets.iter_mut().find(|(x, _)| *x == e) {
                Some((_, names)) => names.push(who),
                None => sets.push((e, vec![who])),
            }
        }
    }
    if sets.len() < 2 {
        return None;
    }
    sets.sort_by(|a, b| a.0.total_cmp(&b.0));
    let list: Vec<String> = sets
        .iter()
        .map(|(e, names)| format!("{e:.1}: {}", names.join(", ")))
        .collect();
    Some(format!(
        "These runs were trained on {} different sets of demonstrations of the same expert \
         (mean return {}); each run is normalized against its own. Demonstrations recorded \
         before they were made on the reproducible kernels depended on the CPU that recorded \
         them.",
        sets.len(),
        list.join("; ")
    ))
}

/// `method`'s row of a task's table (the mean normalized score, its interval, each seed's in
/// the seeds' order); returns the mean with its interval.
fn table_row(md: &mut String, method: Method, runs: &[Finished], s: &Scale) -> (f64, f64, f64) {
    let scores: Vec<f64> = runs
        .iter()
        .map(|r| r.scale(s).norm(r.eval_return))
        .collect();
    let (m, lo, hi) = interval(&scores);
    let mean =
        |f: fn(&Finished) -> f64| imitate::stats::mean(&runs.iter().map(f).collect::<Vec<_>>());
    let seeds: Vec<String> = runs.iter().map(|r| r.seed.to_string()).collect();
    let each: Vec<String> = scores.iter().map(|x| format!("{x:.3}")).collect();
    let steps = mean(|r| r.env_steps as f64);
    let secs = mean(|r| r.seconds);
    let wall = if runs.iter().any(|r| r.wall) {
        " wall"
    } else {
        ""
    };
    let rate = if steps > 0.0 {
        format!("{:.0}", steps / secs)
    } else {
        "-".into()
    };
    let _ = writeln!(
        md,
        "| {method} | {} | {m:.3} | [{lo:.3}, {hi:.3}] | {} | {:.1} | {steps:.0} | {:.3}{wall} | \
         {rate} |",
        seeds.join(","),
        each.join(", "),
        mean(|r| r.eval_return),
        secs / 3600.0
    );
    (m, lo, hi)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A finished run of `seed` with that final return, normalized against `expert_return`.
    pub(super) fn run(seed: u64, eval_return: f64, expert_return: Option<f64>) -> Finished {
        Finished {
            seed,
            eval_return,
            env_steps: 1000,
            seconds: 10.0,
            wall: false,
            expert_return,
            curve: vec![(1000.0, 10.0, eval_return)],
            reeval: Found::Missing,
        }
    }

    /// Each run is normalized against its own demonstrations; the sets are named when a
    /// task's runs differ, and not otherwise.
    #[test]
    fn runs_on_different_demonstrations_are_normalized_against_their_own_and_named() {
        let task = Scale {
            expert: 110.0,
            random: 10.0,
        };
        let (a, b) = (run(0, 60.0, Some(110.0)), run(1, 60.0, Some(210.0)));
        assert_eq!(a.scale(&task).norm(a.eval_return), 0.5);
        assert_eq!(b.scale(&task).norm(b.eval_return), 0.25);
        assert_eq!(run(2, 60.0, None).scale(&task).norm(60.0), 0.5);
        let mut md = String::new();
        let (m, lo, hi) = table_row(&mut md, Method::Dac, &[a, b], &task);
        assert_eq!((m, lo, hi), (0.375, 0.25, 0.5));
        assert!(
            md.starts_with("| dac | 0,1 | 0.375 | [0.250, 0.500] | 0.500, 0.250 | 60.0 |"),
            "{md}"
        );

        let sets = vec![
            (
                Method::Dagger,
                vec![run(0, 1.0, Some(8585.1)), run(1, 1.0, Some(8585.1))],
            ),
            (Method::Dac, vec![run(0, 1.0, Some(8551.8))]),
        ];
        let line = demonstration_sets(&sets).expect("two sets");
        assert!(
            line.contains("2 different sets")
                && line.contains("8551.8: dac seed 0; 8585.1: dagger seed 0, dagger seed 1"),
            "{line}"
        );
        let one = vec![(
            Method::Dac,
            vec![run(0, 1.0, Some(8585.1)), run(1, 1.0, None)],
        )];
        assert_eq!(demonstration_sets(&one), None);
    }

    /// A run's curve is against its CPU time where its metrics log it, else its wall time; a
    /// table row with a run of wall time says so.
    #[test]
    fn hours_are_cpu_time_where_logged_and_marked_wall_time_where_not() {
        let tmp = tempfile::tempdir().expect("tmp");
        let dir = |name: &str, text: &str| {
            let d = tmp.path().join(name);
            std::fs::create_dir_all(&d).expect("dir");
            std::fs::write(d.join(METRICS), text).expect("write");
            d
        };
        let new = dir(
            "new",
            "iteration,env_steps,wall_seconds,cpu_seconds,ep_return_mean\n\
             1,100,20,8,\n2,200,40,16,5\n3,300,60,24,\n",
        );
        let c = curve(&new, "ep_return_mean").expect("metrics");
        assert_eq!(c, vec![(200.0, 16.0, 5.0)]);
        let old = dir(
            "old",
            "iteration,env_steps,wall_seconds,ep_return_mean\n1,100,20,5\n",
        );
        let c = curve(&old, "ep_return_mean").expect("metrics");
        assert_eq!(c, vec![(100.0, 20.0, 5.0)]);

        let s = Scale {
            expert: 110.0,
            random: 10.0,
        };
        let timed = |seed: u64, seconds: f64, wall: bool| Finished {
            seconds,
            wall,
            ..run(seed, 60.0, None)
        };
        let mut md = String::new();
        table_row(&mut md, Method::Dac, &[timed(0, 3600.0, false)], &s);
        assert!(md.ends_with("| 1000 | 1.000 | 0 |\n"), "{md}");
        let mut md = String::new();
        let runs = [timed(0, 3600.0, false), timed(1, 7200.0, true)];
        table_row(&mut md, Method::Dac, &runs, &s);
        assert!(md.ends_with("| 1000 | 1.500 wall | 0 |\n"), "{md}");
    }

    /// An unfinished run's curve is drawn as a line through its normalized returns, by steps
    /// and by hours.
    #[test]
    fn an_unfinished_runs_curve_is_its_normalized_returns() {
        let s = Scale {
            expert: 110.0,
            random: 10.0,
        };
        let r = Unfinished {
            seed: 0,
            env_steps: 2000.0,
            recent_return: 110.0,
            curve: vec![(1000.0, 1800.0, 60.0), (2000.0, 7200.0, 110.0)],
        };
        assert_eq!(
            r.line(&s, false),
            vec![(1000.0, 0.5, 0.5, 0.5), (2000.0, 1.0, 1.0, 1.0)]
        );
        assert_eq!(
            r.line(&s, true),
            vec![(0.5, 0.5, 0.5, 0.5), (2.0, 1.0, 1.0, 1.0)]
        );
    }
}
