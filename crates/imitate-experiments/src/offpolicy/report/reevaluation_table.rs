//! The report's second table per task: the re-evaluation ([`reevaluate`]) of each finished run
//! and of the task's expert, and which of them are out of date.

use super::{interval, Finished};
use crate::offpolicy::reevaluate::{self, Reevaluation};
use crate::pipeline::evaluate::EvalReport;
use crate::report::Scale;
use crate::Result;
use imitate::imitation::Method;
use std::fmt::Write as _;
use std::path::Path;

/// What a directory holds of a policy's re-evaluation.
#[derive(Debug, Clone)]
pub(super) enum Found {
    /// None.
    Missing,
    /// One of the policy as it is now.
    Current(Box<Reevaluation>),
    /// One of an earlier policy (trained on since): out of date, not reported.
    Stale,
}

impl Found {
    /// The re-evaluation where it is current.
    pub(super) fn current(&self) -> Option<&Reevaluation> {
        match self {
            Found::Current(r) => Some(r),
            Found::Missing | Found::Stale => None,
        }
    }

    /// Whether it is of an earlier policy.
    pub(super) fn is_stale(&self) -> bool {
        matches!(self, Found::Stale)
    }
}

/// The re-evaluation in `dir`, current if it is of the policy now in the directory `policy`.
pub(super) fn reevaluation_in(dir: &Path, policy: &Path) -> Result<Found> {
    Ok(match Reevaluation::load(dir)? {
        Some(r) if r.is_current(policy)? => Found::Current(Box::new(r)),
        Some(_) => Found::Stale,
        None => Found::Missing,
    })
}

/// The table of a task's re-evaluated runs ([`reevaluate`]; methods with none are left out),
/// below its expert's row where `expert` (as [`reevaluation_in`] found it) is current, then a
/// line naming what was re-evaluated with an earlier policy; nothing where none has either.
/// `eval_episodes` is the task's final evaluation, which the main table reports.
pub(super) fn reevaluation_table(
    md: &mut String,
    finished: &[(Method, Vec<Finished>)],
    expert: &Found,
    s: &Scale,
    eval_episodes: usize,
) {
    let rows: Vec<(Method, Vec<&Finished>)> = finished
        .iter()
        .map(|(m, runs)| {
            (
                *m,
                runs.iter()
                    .filter(|r| r.reeval.current().is_some())
                    .collect(),
            )
        })
        .filter(|(_, runs): &(Method, Vec<&Finished>)| !runs.is_empty())
        .collect();
    let any = !rows.is_empty() || expert.current().is_some();
    if any {
        let _ = writeln!(
            md,
            "Re-evaluated (`imitate report --offpolicy --reevaluate`): each run's final policy \
             over {} episodes from seed {}, greedy and with sampled actions, alike for every \
             run; the table above is each run's own final evaluation ({eval_episodes} greedy \
             episodes from seed {}).{}\n\n\
             | method | seeds | greedy | 95% CI | per seed | sampled | 95% CI | per seed | \
             greedy return | greedy length |\n|---|---|---|---|---|---|---|---|---|---|",
            reevaluate::EPISODES,
            reevaluate::SEED,
            crate::pipeline::FINAL_EVAL_SEED,
            if expert.current().is_some() {
                " The expert row is the committed expert, whose greedy episodes are the \
                 demonstrations, on the same episodes."
            } else {
                ""
            }
        );
    }
    if let Some(e) = expert.current() {
        let _ = writeln!(
            md,
            "| expert | - | {:.3} | - | - | {:.3} | - | - | {:.1} | {:.0} |",
            s.norm(e.greedy.mean_return),
            s.norm(e.stochastic.mean_return),
            e.greedy.mean_return,
            e.greedy.mean_length
        );
    }
    for (method, runs) in &rows {
        let seeds: Vec<String> = runs.iter().map(|r| r.seed.to_string()).collect();
        let of = |pick: fn(&Reevaluation) -> &EvalReport| -> Vec<(f64, &EvalReport)> {
            runs.iter()
                .filter_map(|r| {
                    let e = pick(r.reeval.current()?);
                    Some((r.scale(s).norm(e.mean_return), e))
                })
                .collect()
        };
        let cells = |xs: &[(f64, &EvalReport)]| {
            let scores: Vec<f64> = xs.iter().map(|x| x.0).collect();
            let (m, lo, hi) = interval(&scores);
            let each: Vec<String> = scores.iter().map(|x| format!("{x:.3}")).collect();
            format!("{m:.3} | [{lo:.3}, {hi:.3}] | {}", each.join(", "))
        };
        let greedy = of(|r| &r.greedy);
        let field = |f: fn(&EvalReport) -> f64| {
            imitate::stats::mean(&greedy.iter().map(|x| f(x.1)).collect::<Vec<_>>())
        };
        let _ = writeln!(
            md,
            "| {method} | {} | {} | {} | {:.1} | {:.0} |",
            seeds.join(","),
            cells(&greedy),
            cells(&of(|r| &r.stochastic)),
            field(|e| e.mean_return),
            field(|e| e.mean_length)
        );
    }
    if any {
        md.push('\n');
    }
    let runs_stale = finished.iter().flat_map(|(m, runs)| {
        runs.iter()
            .filter(|r| r.reeval.is_stale())
            .map(move |r| format!("{m} seed {}", r.seed))
    });
    let expert_stale = expert.is_stale().then(|| reevaluate::EXPERT.to_string());
    let stale: Vec<String> = expert_stale.into_iter().chain(runs_stale).collect();
    if !stale.is_empty() {
        let _ = writeln!(
            md,
            "Re-evaluation out of date (the policy changed since; not in the table): {}. \
             `imitate report --offpolicy --reevaluate` makes it again.\n",
            stale.join(", ")
        );
    }
}

#[cfg(test)]
mod tests {
    use super::super::tests::run;
    use super::*;

    /// An evaluation of `mean` return and `length` steps, greedy or not.
    fn evaluated(mean: f64, length: f64, deterministic: bool) -> EvalReport {
        EvalReport {
            env: "X".into(),
            episodes: reevaluate::EPISODES,
            seed: reevaluate::SEED,
            deterministic,
            mean_return: mean,
            std_return: 0.0,
            mean_length: length,
            expert_return: 110.0,
            random_return: 10.0,
            random_episodes: 100,
            random_seed: Some(10_000),
            normalized_score: 0.0,
            policy: "p".into(),
            algo: "dac".into(),
            episode_returns: Vec::new(),
            episode_lengths: Vec::new(),
        }
    }

    /// The re-evaluation table: the expert's row first, then each method with re-evaluated
    /// runs, their greedy and sampled scores (normalized against each run's own
    /// demonstrations), the greedy return and length; runs re-evaluated on an earlier policy
    /// are named, not averaged in, as is an expert's.
    #[test]
    fn the_reevaluation_table_scores_each_runs_current_reevaluation() {
        let s = Scale {
            expert: 110.0,
            random: 10.0,
        };
        let with = |seed: u64, greedy: f64, sampled: f64, expert: Option<f64>| Finished {
            reeval: Found::Current(Box::new(Reevaluation {
                policy_sha256: String::new(),
                greedy: evaluated(greedy, 1000.0 - 200.0 * seed as f64, true),
                stochastic: evaluated(sampled, 10.0, false),
            })),
            ..run(seed, 0.0, expert)
        };
        let stale = Finished {
            reeval: Found::Stale,
            ..run(2, 0.0, None)
        };
        let finished = vec![
            (Method::Bc, vec![run(0, 0.0, None)]),
            (
                Method::Dac,
                vec![
                    with(0, 60.0, 10.0, None),
                    with(1, 210.0, 110.0, Some(210.0)),
                    stale,
                ],
            ),
        ];
        let expert = Found::Current(Box::new(Reevaluation {
            policy_sha256: String::new(),
            greedy: evaluated(105.0, 990.0, true),
            stochastic: evaluated(100.0, 980.0, false),
        }));
        let mut md = String::new();
        reevaluation_table(&mut md, &finished, &expert, &s, 10);
        assert!(
            md.starts_with("Re-evaluated (`imitate report --offpolicy --reevaluate`): each run's final policy over 100 episodes from seed 20000")
                && md.contains("(10 greedy episodes from seed 10000). The expert row is the committed expert"),
            "{md}"
        );
        // The expert on the task's scale: (105 - 10) / 100, (100 - 10) / 100; first.
        assert!(
            md.contains(
                "|---|\n| expert | - | 0.950 | - | - | 0.900 | - | - | 105.0 | 990 |\n| dac |"
            ),
            "{md}"
        );
        // Seed 1's scale is its own demonstrations': (210 - 10) / 200 = 1, (110 - 10) / 200 = 0.5.
        assert!(
            md.contains(
                "| dac | 0,1 | 0.750 | [0.500, 1.000] | 0.500, 1.000 | 0.250 | [0.000, 0.500] | \
                 0.000, 0.500 | 135.0 | 900 |\n"
            ),
            "{md}"
        );
        assert!(!md.contains("| bc |"), "{md}");
        assert!(
            md.ends_with(
                "Re-evaluation out of date (the policy changed since; not in the table): dac \
                 seed 2. `imitate report --offpolicy --reevaluate` makes it again.\n\n"
            ),
            "{md}"
        );
        let mut none = String::new();
        reevaluation_table(&mut none, &finished[..1], &Found::Missing, &s, 10);
        assert_eq!(none, "");
        let mut stale = String::new();
        reevaluation_table(&mut stale, &finished[..1], &Found::Stale, &s, 10);
        assert_eq!(
            stale,
            "Re-evaluation out of date (the policy changed since; not in the table): expert. \
             `imitate report --offpolicy --reevaluate` makes it again.\n\n"
        );
    }
}
