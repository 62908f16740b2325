//! The paper's claims, and the checks of its normalization beyond it, as data: each row names
//! a claim, its task, the two methods it compares, the metric and the bootstrap seed;
//! [`evaluate`] turns any row into its verdict.

use super::curves::{early_training, late_wobble};
use super::scan::Results;
use super::{Method, RESAMPLES};
use imitate::stats::{bootstrap_diff_ci, mean};
use std::fmt::Write as _;
use Expect::{Better, NoGain};
use Method::{Gail, Gail1, Gail2, GailNorm, GailNormRobust, GailObsNorm};
use Metric::{Early, Final, Steady};
use NotRun::{Omit, SayAs};

/// What a claim compares, one value per run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Metric {
    /// The final normalized score.
    Final,
    /// The mean normalized training return over the first quarter of the budget.
    Early,
    /// Minus the standard deviation of the normalized training return over the second half.
    Steady,
}

impl Metric {
    /// Its values for the runs of `task` and `m`.
    fn values(self, results: &Results, task: &str, m: Method) -> Vec<f64> {
        let runs = || results.runs(task, m);
        match self {
            Final => results.scores(task, m),
            Early => early_training(&runs(), results.scales[task]),
            Steady => late_wobble(&runs(), results.scales[task])
                .into_iter()
                .map(|x| -x)
                .collect(),
        }
    }

    /// What the difference `a - b` measures.
    fn what(self, a: Method, b: Method) -> String {
        match self {
            Final => format!("{} minus {}, final score", label(a), label(b)),
            Early => "mean normalized training return over the first quarter of the budget".into(),
            Steady => "minus the std of the normalized training return over the second half \
                       (higher = steadier)"
                .into(),
        }
    }
}

/// What a claim says of its first method against its second.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Expect {
    /// Higher: held where the 95% CI of the difference is above 0, refuted where below.
    Better,
    /// No gain: held unless the 95% CI of the difference is above 0.
    NoGain,
}

/// What a claim's line is where its task was not run here.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NotRun {
    /// The claim, inconclusive.
    Say,
    /// This text (standing for several claims), inconclusive.
    SayAs(&'static str),
    /// No line.
    Omit,
}

/// One claim: `methods[0]` against `methods[1]` on `task`, by `metric`.
#[derive(Debug, Clone, Copy)]
pub struct Claim {
    /// The claim as the report states it.
    pub text: &'static str,
    /// The task.
    pub task: &'static str,
    /// The method claimed about, and the one it is compared with.
    pub methods: [Method; 2],
    /// What is compared.
    pub metric: Metric,
    /// What is claimed of the difference.
    pub expect: Expect,
    /// The bootstrap's seed.
    pub seed: u64,
    /// Methods without whose runs the claim is left out.
    pub needs: &'static [Method],
    /// Its line where the task was not run.
    pub not_run: NotRun,
}

/// A claim that `a` does better than `b` by `metric`, said inconclusive where the task was not
/// run.
const fn claim(
    text: &'static str,
    task: &'static str,
    methods: [Method; 2],
    metric: Metric,
    seed: u64,
) -> Claim {
    Claim {
        text,
        task,
        methods,
        metric,
        expect: Better,
        seed,
        needs: &[],
        not_run: NotRun::Say,
    }
}

impl Claim {
    /// Claiming no gain instead.
    const fn no_gain(self) -> Self {
        Claim {
            expect: NoGain,
            ..self
        }
    }

    /// Left out without runs of `needs`, and where the task was not run.
    const fn needs(self, needs: &'static [Method]) -> Self {
        Claim {
            needs,
            not_run: Omit,
            ..self
        }
    }

    /// Its line where the task was not run.
    const fn not_run(self, not_run: NotRun) -> Self {
        Claim { not_run, ..self }
    }
}

const CARTPOLE: &str = "CartPole-v1";
const LUNAR: &str = "LunarLander-v3";
const CHEETAH: &str = "HalfCheetah-v5";
const HUMANOID: &str = "Humanoid-v5";

/// The paper's claims (Figs. 6, 7 and 8).
#[rustfmt::skip]
pub const PAPER: &[Claim] = &[
    claim("GAIL-norm beats GAIL on HalfCheetah-v5 (Fig. 7)", CHEETAH, [GailNorm, Gail], Final, 100),
    claim("GAIL-norm beats GAIL on Humanoid-v5 (Fig. 7)", HUMANOID, [GailNorm, Gail], Final, 101),
    claim("No gain from GAIL-norm on CartPole (Fig. 7)", CARTPOLE, [GailNorm, Gail], Final, 200).no_gain(),
    claim("GAIL-norm better than GAIL on LunarLander at the end of training (Fig. 6)", LUNAR, [GailNorm, Gail], Final, 299)
        .not_run(SayAs("GAIL-norm better from early training and more stable on LunarLander (Fig. 6)")),
    claim("GAIL-norm better from early training on LunarLander (Fig. 6)", LUNAR, [GailNorm, Gail], Early, 300).not_run(Omit),
    claim("GAIL-norm more stable on LunarLander (Fig. 6)", LUNAR, [GailNorm, Gail], Steady, 301).not_run(Omit),
    claim("gail-1 alone improves on GAIL on HalfCheetah-v5 (Fig. 8)", CHEETAH, [Gail1, Gail], Final, 400),
    claim("gail-2 alone improves on GAIL on HalfCheetah-v5 (Fig. 8)", CHEETAH, [Gail2, Gail], Final, 401),
    claim("gail-1 alone improves on GAIL on Humanoid-v5 (Fig. 8)", HUMANOID, [Gail1, Gail], Final, 402),
    claim("gail-2 alone improves on GAIL on Humanoid-v5 (Fig. 8)", HUMANOID, [Gail2, Gail], Final, 403),
];

/// Not the paper's: does GAIL-norm fail because of its mid-range step, and how does it compare
/// with the learner's usual observation normalization? Left out where a task or a method has
/// no runs.
#[rustfmt::skip]
pub const NORMALIZATION: &[Claim] = &[
    claim("gail-obsnorm beats GAIL on CartPole-v1", CARTPOLE, [GailObsNorm, Gail], Final, 540).needs(&[GailObsNorm]),
    claim("GAIL-norm beats gail-obsnorm on CartPole-v1", CARTPOLE, [GailNorm, GailObsNorm], Final, 560).needs(&[GailObsNorm]),
    claim("gail-norm-robust beats GAIL on CartPole-v1", CARTPOLE, [GailNormRobust, Gail], Final, 500).needs(&[GailNormRobust, Gail]),
    claim("gail-norm-robust beats GAIL-norm on CartPole-v1", CARTPOLE, [GailNormRobust, GailNorm], Final, 501).needs(&[GailNormRobust, GailNorm]),
    claim("gail-norm-robust beats gail-obsnorm on CartPole-v1", CARTPOLE, [GailNormRobust, GailObsNorm], Final, 502).needs(&[GailNormRobust, GailObsNorm]),
    claim("gail-obsnorm beats GAIL on LunarLander-v3", LUNAR, [GailObsNorm, Gail], Final, 541).needs(&[GailObsNorm]),
    claim("GAIL-norm beats gail-obsnorm on LunarLander-v3", LUNAR, [GailNorm, GailObsNorm], Final, 561).needs(&[GailObsNorm]),
    claim("gail-norm-robust better than GAIL from early training on LunarLander-v3", LUNAR, [GailNormRobust, Gail], Early, 520).needs(&[GailNormRobust]),
    claim("gail-norm-robust beats GAIL on LunarLander-v3", LUNAR, [GailNormRobust, Gail], Final, 503).needs(&[GailNormRobust, Gail]),
    claim("gail-norm-robust beats GAIL-norm on LunarLander-v3", LUNAR, [GailNormRobust, GailNorm], Final, 504).needs(&[GailNormRobust, GailNorm]),
    claim("gail-norm-robust beats gail-obsnorm on LunarLander-v3", LUNAR, [GailNormRobust, GailObsNorm], Final, 505).needs(&[GailNormRobust, GailObsNorm]),
    claim("gail-obsnorm beats GAIL on HalfCheetah-v5", CHEETAH, [GailObsNorm, Gail], Final, 542).needs(&[GailObsNorm]),
    claim("GAIL-norm beats gail-obsnorm on HalfCheetah-v5", CHEETAH, [GailNorm, GailObsNorm], Final, 562).needs(&[GailObsNorm]),
    claim("gail-norm-robust beats GAIL on HalfCheetah-v5", CHEETAH, [GailNormRobust, Gail], Final, 506).needs(&[GailNormRobust, Gail]),
    claim("gail-norm-robust beats GAIL-norm on HalfCheetah-v5", CHEETAH, [GailNormRobust, GailNorm], Final, 507).needs(&[GailNormRobust, GailNorm]),
    claim("gail-norm-robust beats gail-obsnorm on HalfCheetah-v5", CHEETAH, [GailNormRobust, GailObsNorm], Final, 508).needs(&[GailNormRobust, GailObsNorm]),
    claim("gail-obsnorm beats GAIL on Humanoid-v5", HUMANOID, [GailObsNorm, Gail], Final, 543).needs(&[GailObsNorm]),
    claim("GAIL-norm beats gail-obsnorm on Humanoid-v5", HUMANOID, [GailNorm, GailObsNorm], Final, 563).needs(&[GailObsNorm]),
    claim("gail-norm-robust beats GAIL on Humanoid-v5", HUMANOID, [GailNormRobust, Gail], Final, 509).needs(&[GailNormRobust, Gail]),
    claim("gail-norm-robust beats GAIL-norm on Humanoid-v5", HUMANOID, [GailNormRobust, GailNorm], Final, 510).needs(&[GailNormRobust, GailNorm]),
    claim("gail-norm-robust beats gail-obsnorm on Humanoid-v5", HUMANOID, [GailNormRobust, GailObsNorm], Final, 511).needs(&[GailNormRobust, GailObsNorm]),
];

/// A method as the claims name it: the paper's GAIL and GAIL-norm, the others by their names.
fn label(m: Method) -> &'static str {
    match m {
        Gail => "GAIL",
        GailNorm => "GAIL-norm",
        m => m.name(),
    }
}

/// The claim as shown and its verdict from the runs of `results`; `None` where it is left out.
pub fn evaluate(claim: &Claim, results: &Results) -> Option<(&'static str, String)> {
    let task = claim.task;
    if !results.has(task) {
        let not_run = match results.baseline {
            crate::layout::Baseline::Paper => format!("inconclusive: {task} was not run here"),
            crate::layout::Baseline::Tuned => match imitate::imitation::tuned::for_task(task) {
                Ok(_) => format!(
                    "inconclusive: {task} has no tuned baseline run yet (its preset exists: \
                     `imitate reproduce all --baseline tuned --tasks {task}` makes them)"
                ),
                Err(_) => {
                    format!("inconclusive: {task} has no tuned baseline run (no committed sweep)")
                }
            },
        };
        return match claim.not_run {
            NotRun::Say => Some((claim.text, not_run)),
            SayAs(text) => Some((text, not_run)),
            Omit => None,
        };
    }
    if claim
        .needs
        .iter()
        .any(|&m| results.runs(task, m).is_empty())
    {
        return None;
    }
    let [a, b] = claim.methods;
    let (xa, xb) = (
        claim.metric.values(results, task, a),
        claim.metric.values(results, task, b),
    );
    let what = claim.metric.what(a, b);
    let verdict = if xa.len() < 2 || xb.len() < 2 {
        match claim.expect {
            Better => format!("inconclusive: {what}: fewer than 2 seeds each"),
            NoGain => "inconclusive: fewer than 2 seeds each".into(),
        }
    } else {
        let (lo, hi) = bootstrap_diff_ci(&xa, &xb, RESAMPLES, 0.05, claim.seed);
        let d = mean(&xa) - mean(&xb);
        let ci = format!("{d:+.3}, 95% CI [{lo:+.3}, {hi:+.3}]");
        match claim.expect {
            Better if lo > 0.0 => format!("held: {what}: difference {ci}"),
            Better if hi < 0.0 => {
                format!("did not hold (the opposite is significant): {what}: difference {ci}")
            }
            Better => format!("inconclusive at this budget: {what}: difference {ci}"),
            NoGain if lo > 0.0 => format!(
                "did not hold ({} is better): {} minus {} {ci}",
                label(a),
                label(a),
                label(b)
            ),
            NoGain => format!("held: {} minus {} {ci}", label(a), label(b)),
        }
    };
    Some((claim.text, verdict))
}

/// The claims' sections of `REPORT.md`: the paper's, then the normalization checks.
pub fn sections(md: &mut String, results: &Results) {
    let lines = |md: &mut String, claims: &[Claim]| {
        for (text, verdict) in claims.iter().filter_map(|c| evaluate(c, results)) {
            let _ = writeln!(md, "- *{text}*: {verdict}");
        }
    };
    let under = super::tables::under(results);
    let _ = writeln!(md, "\n## The paper's claims{under}\n");
    lines(md, PAPER);
    let _ = writeln!(
        md,
        "\n## Beyond the paper: normalization{under}\n\n\
         `gail-norm-robust` is GAIL-norm without Eqs. 4-5 (the division by the mid-range \
         (min + max) / 2): attention and the residual robust z-score only. `gail-obsnorm` is \
         plain GAIL whose PPO learner normalizes the policy's and value function's inputs with \
         running statistics (SB3's `VecNormalize`); its discriminator sees raw states.\n"
    );
    lines(md, NORMALIZATION);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_claim_has_its_own_seed_and_compares_two_methods() {
        let all: Vec<&Claim> = PAPER.iter().chain(NORMALIZATION).collect();
        let mut seeds: Vec<u64> = all.iter().map(|c| c.seed).collect();
        seeds.sort();
        seeds.dedup();
        assert_eq!(seeds.len(), all.len());
        for c in all {
            assert_ne!(c.methods[0], c.methods[1], "{}", c.text);
            assert!(c.needs.iter().all(|m| c.methods.contains(m)), "{}", c.text);
        }
    }
}
