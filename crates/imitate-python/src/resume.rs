//! `train(..., resume=True)`: the run in `out` continues with the configuration saved in its
//! `config.json`, as `imitate train --resume` and `imitate expert --resume` do. A call may change
//! its budget (`steps`; DAgger's `config={"dagger": {"rounds": n}}`) and its final evaluation
//! (`eval_episodes`). `algo` and `env` must be the saved run's, and everything else that would
//! change its training (demonstrations, expert, seed, config, preset, `force`) is refused rather
//! than ignored.

use crate::errors::bad_arg;
use crate::overrides;
use imitate_experiments::pipeline::{NewBudget, ResumeOverrides};
use imitate_experiments::run::CONFIG;
use pyo3::prelude::*;
use serde_json::Value;
use std::path::Path;

/// What a resumed run trains to.
pub enum Plan {
    /// An expert (PPO or SAC): this many environment steps, or its saved budget.
    Expert(Option<u64>),
    /// An imitation method.
    Imitation(NewBudget),
}

/// The arguments of a `resume=True` call.
pub struct Resume<'a> {
    /// `algo` as given.
    pub algo: &'a str,
    /// The id `env` resolved to.
    pub env_id: &'a str,
    /// The run directory.
    pub out: &'a Path,
    /// The new budget, if given.
    pub steps: Option<u64>,
    /// The new evaluation, if given.
    pub eval_episodes: Option<usize>,
}

impl Resume<'_> {
    /// Refuses the first argument of `given` (name, whether it was given) that was given.
    pub fn refuse_given(&self, given: &[(&str, bool)]) -> PyResult<()> {
        match given.iter().find(|(_, g)| *g) {
            Some((name, _)) => Err(bad_arg(
                name,
                format!(
                    "resume=True continues the run in {} with its saved {name}; pass none",
                    self.out.display()
                ),
            )),
            None => Ok(()),
        }
    }

    /// The evaluation settings that replace the saved ones.
    pub fn overrides(&self) -> ResumeOverrides {
        ResumeOverrides {
            eval_episodes: self.eval_episodes,
            checkpoint_every: None,
        }
    }

    /// Checks the call against the saved run and says what it trains to; `config` may only be
    /// DAgger's new rounds. A directory without a saved configuration is left for the pipeline
    /// to refuse.
    pub fn plan(&self, config: Option<&Bound<'_, PyAny>>) -> PyResult<(Plan, Option<u64>)> {
        let saved = self.saved()?;
        let algo = saved.as_ref().map_or(self.algo.to_string(), saved_algo);
        if let Some(s) = &saved {
            self.check_saved(&algo, s)?;
        }
        let seed = saved.as_ref().and_then(|s| s.get("seed")?.as_u64());
        let rounds = self.rounds(&algo, overrides::to_json(config)?)?;
        let plan = match (algo.as_str(), self.steps, rounds) {
            ("ppo" | "sac", steps, _) => Plan::Expert(steps),
            ("dagger", Some(_), _) => {
                return Err(bad_arg(
                    "steps",
                    "DAgger's budget is its rounds: config={\"dagger\": {\"rounds\": n}}",
                ))
            }
            ("bc", Some(_), _) => return Err(bad_arg("steps", "BC takes no environment steps")),
            (_, _, Some(n)) => Plan::Imitation(NewBudget::Rounds(n)),
            (_, Some(n), None) => Plan::Imitation(NewBudget::Steps(n)),
            (_, None, None) => Plan::Imitation(NewBudget::Saved),
        };
        Ok((plan, seed))
    }

    /// The saved `config.json`, if there is one.
    fn saved(&self) -> PyResult<Option<Value>> {
        let path = self.out.join(CONFIG);
        if !path.exists() {
            return Ok(None);
        }
        imitate::io::read_json(&path)
            .map(Some)
            .map_err(crate::errors::to_py)
    }

    /// Refuses an `algo` or `env` that is not the saved run's.
    fn check_saved(&self, algo: &str, saved: &Value) -> PyResult<()> {
        let at = self.out.display();
        if algo != self.algo {
            let given = self.algo;
            return Err(bad_arg(
                "algo",
                format!("the run in {at} is `{algo}`, not `{given}`"),
            ));
        }
        match saved.get("env_id").and_then(Value::as_str) {
            Some(env) if env != self.env_id => Err(bad_arg(
                "env",
                format!("the run in {at} is on `{env}`, not `{}`", self.env_id),
            )),
            _ => Ok(()),
        }
    }

    /// DAgger's new rounds from `config`, the only change a resumed run takes from it.
    fn rounds(&self, algo: &str, config: Option<Value>) -> PyResult<Option<usize>> {
        let Some(config) = config else {
            return Ok(None);
        };
        let rounds = config
            .as_object()
            .filter(|c| c.len() == 1)
            .and_then(|c| c.get("dagger")?.as_object())
            .filter(|d| d.len() == 1)
            .and_then(|d| d.get("rounds")?.as_u64());
        match rounds {
            Some(n) if algo == "dagger" => usize::try_from(n)
                .map(Some)
                .map_err(|_| bad_arg("config", "dagger.rounds is too large")),
            _ => Err(bad_arg(
                "config",
                "resume=True continues the saved configuration; the one change it takes is \
                 DAgger's rounds, config={\"dagger\": {\"rounds\": n}}",
            )),
        }
    }
}

/// The algorithm a saved configuration ran: an imitation run's `method` (`algo` in files
/// written before the method registry), else the expert's learner.
fn saved_algo(saved: &Value) -> String {
    let method = saved.get("method").or_else(|| saved.get("algo"));
    match method.and_then(Value::as_str) {
        Some(m) => m.to_string(),
        None if saved.get("sac").is_some_and(|s| !s.is_null()) => "sac".into(),
        None => "ppo".into(),
    }
}
