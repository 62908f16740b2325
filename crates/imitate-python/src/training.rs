//! `imitate.train` and `imitate.record_demos`: every algorithm of the command line from
//! Python, into a run directory that `imitate train --resume` (or `resume=True`) continues.
//! The GIL is released while the learners run.

use crate::demos::Demonstrations;
use crate::env_arg::{self, EnvArg};
use crate::errors::{bad_arg, IntoPy};
use crate::evaluation::policy_arg;
use crate::overrides;
use crate::policy::Policy;
use crate::progress::{Progress, Show};
use crate::resume::{Plan, Resume};
use imitate::eval;
use imitate::imitation::{tuned, Demonstrations as Demos, Method};
use imitate::rl::{PpoConfig, SacConfig};
use imitate_experiments::pipeline::{
    self, ExpertConfig, OutputMode, Tick, TrainConfig, TrainOutcome, EXPERT_STEPS, IMITATION_STEPS,
};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::path::{Path, PathBuf};

/// What a call trains: an expert on the reward, or an imitation method.
enum Algo {
    Ppo,
    Sac,
    Imitation(Method),
}

fn parse_algo(algo: &str) -> PyResult<Algo> {
    match algo {
        "ppo" => Ok(Algo::Ppo),
        "sac" => Ok(Algo::Sac),
        name => serde_json::from_value(serde_json::Value::String(name.into()))
            .map(Algo::Imitation)
            .map_err(|_| {
                let names: Vec<&str> = Method::ALL.iter().map(|m| m.name()).collect();
                bad_arg(
                    "algo",
                    format!("unknown `{name}`; expected ppo, sac, {}", names.join(", ")),
                )
            }),
    }
}

/// The output directory: `out`, or a new temporary one.
fn out_dir(py: Python<'_>, out: Option<PathBuf>, algo: &str) -> PyResult<PathBuf> {
    match out {
        Some(o) => Ok(o),
        None => {
            let kwargs = PyDict::new(py);
            kwargs.set_item("prefix", format!("imitate-{algo}-"))?;
            py.import("tempfile")?
                .call_method("mkdtemp", (), Some(&kwargs))?
                .extract()
        }
    }
}

/// Trains `algo` on `env` and returns the trained policy (its run directory is `out`, or a
/// new temporary directory).
///
/// * `algo`: `ppo` or `sac` (an expert on the environment's reward; PPO on a reward AIRL
///   learned with `config={"reward": {"run": DIR, "terms": "base" | "shaped"}}`), or an
///   imitation method: `bc`, `gail`, `gail-1`, `gail-2`, `gail-norm`, `gail-norm-robust`,
///   `gail-obsnorm`, `airl`, `dagger` (which needs `expert`), `dac` and `sqil` (on SAC,
///   discrete SAC for a discrete action space; their settings under `config={"dac": {...}}` / `{"sqil": {...}}`).
/// * `env`: a native id, any Gymnasium id, a `gymnasium.Env`, a function returning one, or a
///   Gymnasium vector environment.
/// * `demos`: a `Demonstrations` or the path of a `.npz` file (imitation methods).
/// * `seed`: the seed of everything random (default 0; a resumed run keeps its own).
/// * `steps`: the environment-step budget (default 150,000 for experts, 200,000 for the
///   adversarial methods; BC takes none; DAgger's is its rounds x round steps).
/// * `disc_preset`: `"paper"` (the method's discriminator settings, the default) or `"tuned"`
///   (the settings a committed sweep chose for the environment; adversarial methods), applied
///   before `config`.
/// * `config`: a dict replacing fields of the saved configuration (`config.json`), nested
///   dicts for nested fields, e.g. `{"gail": {"disc_lr": 1e-4}}`.
/// * `resume`: continue the run in `out` from its checkpoint with its saved configuration.
///   `algo` and `env` must be the saved run's; `steps` is its new budget (DAgger's is
///   `config={"dagger": {"rounds": n}}`, the only `config` taken) and `eval_episodes` its new
///   evaluation; `demos`, `expert`, `seed`, `disc_preset` and `force` are refused. A finished
///   run trains on to a larger budget.
/// * `progress`: show a progress line (`True`), nothing (`False`), or call
///   `progress(done, total, latest)`.
///
/// Ctrl-C stops training after the current iteration, with its checkpoint saved, and raises
/// `KeyboardInterrupt`.
#[pyfunction]
#[pyo3(signature = (
    algo, env, demos = None, *, steps = None, seed = None, config = None, out = None,
    expert = None, eval_episodes = None, resume = false, force = false, progress = None,
    disc_preset = None
))]
#[allow(clippy::too_many_arguments)]
pub fn train(
    py: Python<'_>,
    algo: &str,
    env: &Bound<'_, PyAny>,
    demos: Option<&Bound<'_, PyAny>>,
    steps: Option<u64>,
    seed: Option<u64>,
    config: Option<&Bound<'_, PyAny>>,
    out: Option<PathBuf>,
    expert: Option<&Bound<'_, PyAny>>,
    eval_episodes: Option<usize>,
    resume: bool,
    force: bool,
    progress: Option<&Bound<'_, PyAny>>,
    disc_preset: Option<&str>,
) -> PyResult<Policy> {
    let parsed = parse_algo(algo)?;
    let tuned = parse_disc_preset(disc_preset, &parsed, algo)?;
    let expert_algo = matches!(parsed, Algo::Ppo | Algo::Sac);
    if expert_algo && (demos.is_some() || expert.is_some()) {
        return Err(bad_arg(
            "demos",
            "an expert (algo ppo or sac) learns from the environment's reward: pass no demos or expert",
        ));
    }
    let arg = env_arg::resolve(py, env)?;
    if resume && out.is_none() {
        return Err(bad_arg(
            "out",
            "resume=True needs the run directory to continue",
        ));
    }
    let out = out_dir(py, out, algo)?;
    let show = match progress {
        Some(p) => Show::from_arg(p, algo)?,
        None => Show::Line(algo.to_string()),
    };
    let mut progress = Progress::new(show);
    if resume {
        let r = Resume {
            algo,
            env_id: &arg.id,
            out: &out,
            steps,
            eval_episodes,
        };
        r.refuse_given(&[
            ("demos", demos.is_some()),
            ("expert", expert.is_some()),
            ("seed", seed.is_some()),
            ("disc_preset", disc_preset.is_some()),
            ("force", force),
        ])?;
        return resume_run(py, progress, &r, config);
    }
    let seed = seed.unwrap_or(0);
    let job = Job {
        arg: &arg,
        out: &out,
        steps,
        seed,
        eval_episodes,
    };
    let mode = OutputMode {
        force,
        resume: false,
    };
    let result = match parsed {
        Algo::Ppo | Algo::Sac => {
            let c = job.expert_config(matches!(parsed, Algo::Sac), config)?;
            run(py, &mut progress, |tick| {
                pipeline::train_expert(c, &out, mode, tick)
            })
        }
        Algo::Imitation(method) => {
            let c = job.imitation_config((method, tuned), demos, expert, config)?;
            run(py, &mut progress, |tick| {
                pipeline::train_imitation(c, &out, mode, tick)
            })
        }
    };
    finish(py, progress, result, seed)
}

/// Whether `disc_preset` asks for the tuned discriminator settings (`"tuned"`, adversarial
/// methods only) or the method's own (`"paper"`, or none).
fn parse_disc_preset(disc_preset: Option<&str>, parsed: &Algo, algo: &str) -> PyResult<bool> {
    match (disc_preset, parsed) {
        (None | Some("paper"), _) => Ok(false),
        (Some("tuned"), Algo::Imitation(m)) if m.is_adversarial() => Ok(true),
        (Some("tuned"), _) => Err(bad_arg(
            "disc_preset",
            format!("is for adversarial methods, not {algo}"),
        )),
        (Some(other), _) => Err(bad_arg(
            "disc_preset",
            format!("unknown `{other}`; expected paper or tuned"),
        )),
    }
}

/// Continues the run `r` names from its checkpoint, with its saved configuration.
fn resume_run(
    py: Python<'_>,
    mut progress: Progress,
    r: &Resume<'_>,
    config: Option<&Bound<'_, PyAny>>,
) -> PyResult<Policy> {
    let (plan, saved_seed) = r.plan(config)?;
    let out = r.out;
    let result = run(py, &mut progress, |tick| match plan {
        Plan::Expert(steps) => pipeline::resume_expert(out, steps, r.overrides(), tick),
        Plan::Imitation(b) => pipeline::resume_imitation(out, b, r.overrides(), tick),
    });
    finish(py, progress, result, saved_seed.unwrap_or(0))
}

/// The trained policy of `result` (the progress callback's error first, if it raised one);
/// its stochastic actions drawn from a generator seeded `seed`.
fn finish(
    py: Python<'_>,
    mut progress: Progress,
    result: imitate::Result<TrainOutcome>,
    seed: u64,
) -> PyResult<Policy> {
    progress.finish(py);
    if let Some(e) = progress.error.take() {
        return Err(e);
    }
    let outcome = result.py()?;
    Policy::open(outcome.dir, seed)
}

/// Runs `job` with the GIL released, ticking `progress`.
fn run(
    py: Python<'_>,
    progress: &mut Progress,
    job: impl FnOnce(pipeline::OnTick<'_>) -> imitate::Result<TrainOutcome> + Send,
) -> imitate::Result<TrainOutcome> {
    imitate::interrupt::clear();
    let out = py.detach(|| job(&mut |t: Tick| progress.tick(t)));
    imitate::interrupt::clear();
    out
}

/// The arguments every algorithm shares.
struct Job<'a> {
    arg: &'a EnvArg,
    out: &'a Path,
    steps: Option<u64>,
    seed: u64,
    eval_episodes: Option<usize>,
}

impl Job<'_> {
    /// An expert's configuration, as `imitate expert` makes it, with `config` applied.
    fn expert_config(
        &self,
        sac: bool,
        config: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<ExpertConfig> {
        let (id, steps) = (&self.arg.id, self.steps.unwrap_or(EXPERT_STEPS));
        let mut c = if sac {
            ExpertConfig::sac(id, self.seed, steps, SacConfig::default())
        } else {
            ExpertConfig::ppo(id, self.seed, steps, PpoConfig::default())
        };
        c.eval_episodes = self.eval_episodes.unwrap_or(c.eval_episodes);
        let c: ExpertConfig = overrides::apply(&c, config)?;
        c.validate().py()?;
        Ok(c)
    }

    /// An imitation method's configuration, as `imitate train` makes it, with `config` applied.
    fn imitation_config(
        &self,
        (method, tuned): (Method, bool),
        demos: Option<&Bound<'_, PyAny>>,
        expert: Option<&Bound<'_, PyAny>>,
        config: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<TrainConfig> {
        let demos = match demos {
            Some(d) => self.demos_path(d)?,
            None => return Err(bad_arg("demos", "an imitation method needs demonstrations")),
        };
        let steps = self.steps.unwrap_or(IMITATION_STEPS);
        let ppo = PpoConfig::default();
        let mut c = TrainConfig::for_method(method, &self.arg.id, demos, self.seed, steps, ppo);
        c.eval_episodes = self.eval_episodes.unwrap_or(c.eval_episodes);
        if let Some(g) = c.gail.take_if(|_| tuned) {
            c.gail = Some(tuned::for_task(&self.arg.id).py()?.apply(g));
        }
        c.expert = match (expert, method) {
            (Some(e), Method::Dagger) => Some(policy_arg(e)?.get().dir.clone()),
            (None, Method::Dagger) => {
                return Err(bad_arg(
                    "expert",
                    "dagger needs the expert that labels its states",
                ))
            }
            (Some(_), m) => return Err(bad_arg("expert", format!("is for dagger, not {m}"))),
            (None, _) => None,
        };
        let mut c: TrainConfig = overrides::apply(&c, config)?;
        if let Some(d) = &c.dagger {
            c.total_steps = d.total_steps();
        }
        c.validate().py()?;
        Ok(c)
    }

    /// The demonstrations file: a path as given; a `Demonstrations` saved in the run
    /// directory as `demos.npz`.
    fn demos_path(&self, demos: &Bound<'_, PyAny>) -> PyResult<PathBuf> {
        if let Ok(d) = demos.cast::<Demonstrations>() {
            let path = self.out.join("demos.npz");
            std::fs::create_dir_all(self.out)
                .map_err(|e| imitate::Error::io(self.out, e))
                .py()?;
            d.get().inner.save(&path).py()?;
            return Ok(path);
        }
        demos.extract::<PathBuf>().map_err(|_| {
            bad_arg(
                "demos",
                "expected a Demonstrations or the path of a .npz file",
            )
        })
    }
}

/// Records `episodes` episodes of `policy` on `env` (default: the policy's environment),
/// episode `k` reset with seed `seed + k`, greedy unless `deterministic=False`; saved to `out`
/// if given. The policy acts on the reproducible kernels, so the demonstrations are the same
/// on every CPU.
#[pyfunction]
#[pyo3(signature = (policy, env = None, episodes = 50, seed = 0, deterministic = true, out = None))]
pub fn record_demos(
    py: Python<'_>,
    policy: &Bound<'_, PyAny>,
    env: Option<&Bound<'_, PyAny>>,
    episodes: usize,
    seed: u64,
    deterministic: bool,
    out: Option<PathBuf>,
) -> PyResult<Demonstrations> {
    let policy = policy_arg(policy)?;
    let policy = policy.get();
    eval::EPISODES.check_usize("episodes", episodes).py()?;
    let id = pyo3::types::PyString::new(py, &policy.meta.env_id);
    let arg = env_arg::resolve(py, env.unwrap_or(id.as_any()))?;
    let expert = Some(policy.dir.clone());
    let inner = py
        .detach(|| {
            Demos::record(
                &policy.actor,
                &arg.id,
                episodes,
                seed,
                deterministic,
                expert,
            )
        })
        .py()?;
    if let Some(path) = out {
        inner.save(&path).py()?;
    }
    Ok(Demonstrations { inner })
}
