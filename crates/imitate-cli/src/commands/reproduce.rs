//! `imitate reproduce`: the paper's figures over several seeds (resumable), then the report.

use anyhow::{Context, Result};
use clap::ValueEnum;
use imitate_experiments::reproduce::{Event, JOBS, SEEDS};
use std::path::PathBuf;

#[derive(Clone, Copy, ValueEnum, PartialEq)]
pub enum FigArg {
    /// GAIL against GAIL-norm on LunarLander-v3.
    Fig6,
    /// BC, GAIL and GAIL-norm on CartPole-v1, HalfCheetah-v5, Humanoid-v5.
    Fig7,
    /// GAIL-1, GAIL-2 and GAIL-norm (and GAIL) on the same tasks.
    Fig8,
    /// Not in the paper: GAIL, GAIL-norm, GAIL-norm without its mid-range step, and GAIL with
    /// the learner's running observation normalization, on all four tasks.
    Normalization,
    /// The three figures and the normalization check.
    All,
    /// Not in the paper: BC, DAgger, the tuned GAIL, DAC and SQIL on HalfCheetah-v5,
    /// Humanoid-v5 and LunarLanderContinuous-v3, per environment step and per hour, into
    /// OUT/offpolicy (budgets: --offpolicy-config; --baseline does not apply).
    Offpolicy,
}

#[derive(Clone, Copy, ValueEnum)]
pub enum BudgetArg {
    /// The budgets of the config file's `full` entries.
    Full,
    /// Scaled down, for a smoke test in minutes.
    Quick,
}

impl From<BudgetArg> for imitate_experiments::layout::Budget {
    fn from(b: BudgetArg) -> Self {
        match b {
            BudgetArg::Full => Self::Full,
            BudgetArg::Quick => Self::Quick,
        }
    }
}

#[derive(Clone, Copy, ValueEnum, PartialEq)]
pub enum BaselineArg {
    /// The paper's Table 1 settings for every method.
    Paper,
    /// The tuned settings of each task with a committed sweep (CartPole-v1, LunarLander-v3,
    /// HalfCheetah-v5), the methods' own ideas on top; other tasks are skipped.
    Tuned,
    /// Both: the figures twice.
    Both,
}

impl BaselineArg {
    /// The baselines it names, the paper's first.
    pub fn baselines(self) -> &'static [imitate_experiments::layout::Baseline] {
        use imitate_experiments::layout::Baseline;
        match self {
            BaselineArg::Paper => &Baseline::ALL[..1],
            BaselineArg::Tuned => &Baseline::ALL[1..],
            BaselineArg::Both => &Baseline::ALL,
        }
    }

    fn name(self) -> &'static str {
        match self {
            BaselineArg::Paper => "paper",
            BaselineArg::Tuned => "tuned",
            BaselineArg::Both => "both",
        }
    }
}

#[derive(Clone, Copy, ValueEnum, PartialEq)]
pub enum ExecutorArg {
    /// This machine, --jobs runs at a time.
    Local,
    /// One Ray task per run on the Ray cluster at --address.
    Ray,
}

#[derive(clap::Args)]
pub struct Args {
    /// Which figure.
    #[arg(value_enum)]
    figure: FigArg,
    #[arg(long, default_value_t = 5, help = format!(
        "Seeds per method and task (0..N), N from {} to {}", SEEDS.min, SEEDS.max))]
    seeds: u64,
    /// Budget.
    #[arg(long, value_enum, default_value = "full")]
    budget: BudgetArg,
    /// The discriminator settings the adversarial methods start from.
    #[arg(long, value_enum, default_value = "both")]
    baseline: BaselineArg,
    #[arg(long, help = format!(
        "Runs in parallel, {} to {} (default: the number of cores), each on `--threads` threads (default 1)",
        JOBS.min, JOBS.max))]
    jobs: Option<usize>,
    /// Results directory.
    #[arg(long, default_value = "results")]
    out: PathBuf,
    /// Budgets per task.
    #[arg(long, default_value = "experiments/budgets.toml")]
    config: PathBuf,
    /// Budgets of `reproduce offpolicy`, per task and method.
    #[arg(long, default_value = "experiments/offpolicy.toml")]
    offpolicy_config: PathBuf,
    /// Only these tasks (comma separated; default: every one of the figures, or of the
    /// off-policy budgets file). The report covers every finished run.
    #[arg(long, value_delimiter = ',')]
    tasks: Vec<String>,
    /// Only these methods (comma separated; default: every one of the figures; for `offpolicy`
    /// bc, dagger, gail, dac, sqil). The report covers every finished run.
    #[arg(long, value_delimiter = ',')]
    methods: Vec<imitate::imitation::Method>,
    /// Where the runs execute.
    #[arg(long, value_enum, default_value = "local")]
    executor: ExecutorArg,
    /// With --executor ray: the Ray cluster's address, HOST:PORT of its head (`ray start --head
    /// --port PORT`). The binary and --out must be at the same paths on every node.
    #[arg(long, value_name = "HOST:PORT")]
    address: Option<String>,
    /// With --executor ray: the Python that runs the Ray driver (it must import ray). Default:
    /// the IMITATE_PYTHON environment variable, else python3.
    #[arg(long)]
    python: Option<PathBuf>,
}

/// Refuses flags that do not go with the executor (before the results directory is locked).
fn check_executor(a: &Args) -> Result<()> {
    match a.executor {
        ExecutorArg::Ray if a.address.is_none() => anyhow::bail!(
            "--executor ray needs --address HOST:PORT, the Ray cluster's head (`ray start --head \
             --port PORT` starts one)"
        ),
        ExecutorArg::Ray if a.jobs.is_some() => anyhow::bail!(
            "--jobs is the local executor's; with --executor ray the cluster runs as many runs \
             at a time as it has CPUs"
        ),
        ExecutorArg::Local if a.address.is_some() || a.python.is_some() => anyhow::bail!(
            "--address and --python are for --executor ray (the default executor, local, runs \
             here)"
        ),
        _ => Ok(()),
    }
}

/// ` --tasks A,B --methods C` for the selection given (empty without one).
fn selection_flags(tasks: &[String], methods: &[imitate::imitation::Method]) -> String {
    let mut s = String::new();
    if !tasks.is_empty() {
        s += &format!(" --tasks {}", tasks.join(","));
    }
    if !methods.is_empty() {
        let names: Vec<&str> = methods.iter().map(|m| m.name()).collect();
        s += &format!(" --methods {}", names.join(","));
    }
    s
}

/// Runs `imitate reproduce`.
pub fn run(a: Args) -> Result<()> {
    use imitate_experiments::layout::{Budget, Budgets, Figure};
    use imitate_experiments::reproduce::{self, Scope};
    check_executor(&a)?;
    if a.executor == ExecutorArg::Local {
        // Every run going stops after its iteration with its checkpoint; rerunning continues.
        // (With Ray, the driver and its tasks take the signal themselves.)
        crate::signals::stop_training_on_signals()?;
    }
    if a.figure == FigArg::Offpolicy {
        return offpolicy(&a);
    }
    let ray = a.executor == ExecutorArg::Ray;
    if let (true, Some(address)) = (ray, &a.address) {
        super::ray_executor::check_reachable(address)?;
    }
    let budgets = Budgets::load(&a.config)?;
    let figures: Vec<Figure> = match a.figure {
        FigArg::Fig6 => vec![Figure::Fig6],
        FigArg::Fig7 => vec![Figure::Fig7],
        FigArg::Fig8 => vec![Figure::Fig8],
        FigArg::Normalization => vec![Figure::Normalization],
        FigArg::All => Figure::ALL.to_vec(),
        FigArg::Offpolicy => unreachable!("handled above"),
    };
    let budget = Budget::from(a.budget);
    let jobs = a.jobs.unwrap_or_else(|| {
        std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1)
    });
    reproduce::check_counts(a.seeds, jobs)?;
    let scope = Scope {
        figures: &figures,
        baselines: a.baseline.baselines(),
        seeds: a.seeds,
        budget,
        tasks: &a.tasks,
        methods: &a.methods,
    };
    scope.check_selection()?;
    // Held until the report is written: a second reproduce or a report is refused meanwhile.
    let _lock = imitate_experiments::layout::lock_results(&a.out)?;
    let on_event = |e: Event| print_event(e, ray, jobs);
    let selection = selection_flags(&a.tasks, &a.methods);
    let command = format!(
        "imitate reproduce {} --seeds {} --budget {} --baseline {}{selection} {} --out {}",
        match a.figure {
            FigArg::Fig6 => "fig6",
            FigArg::Fig7 => "fig7",
            FigArg::Fig8 => "fig8",
            FigArg::Normalization => "normalization",
            FigArg::All => "all",
            FigArg::Offpolicy => "offpolicy",
        },
        a.seeds,
        budget.name(),
        a.baseline.name(),
        if ray {
            "--executor ray".to_string()
        } else {
            format!("--jobs {jobs}")
        },
        a.out.display()
    );
    let into = || format!("reproducing into {}", a.out.display());
    if let (true, Some(address)) = (ray, a.address.clone()) {
        // The tasks may run on any node, in any directory.
        let out = std::path::absolute(&a.out).with_context(into)?;
        let plan = reproduce::prepare(&scope, &out, &budgets, &on_event).with_context(into)?;
        let cluster = super::ray_executor::RayCluster {
            address,
            python: super::ray_executor::python(a.python.clone()),
        };
        let runs = super::ray_executor::paper_runs(&plan, budget, &out, &budgets)?;
        let done_before = plan.total - plan.todo.len();
        let on_finished = |i: usize, p: super::ray_executor::Progress| {
            on_event(Event::Finished {
                key: plan.todo[i].clone(),
                done: p.done,
                total: p.total,
                running: p.running,
                eta_seconds: p.eta_seconds,
            })
        };
        super::ray_executor::run(&runs, done_before, &cluster, &on_finished).with_context(into)?;
    } else {
        reproduce::reproduce(&scope, jobs, &a.out, &budgets, &on_event).with_context(into)?;
    }
    // COMMAND keeps every distinct command that added runs, oldest first.
    let mut commands = std::fs::read_to_string(a.out.join("COMMAND")).unwrap_or_default();
    if commands.lines().last().map(str::trim) != Some(command.as_str()) {
        commands.push_str(&command);
        commands.push('\n');
        imitate::io::write_atomic(&a.out.join("COMMAND"), commands.as_bytes())?;
    }
    let r = imitate_experiments::report::report(&a.out, &budgets, &commands)?;
    super::report::print_summary(&r);
    Ok(())
}

/// Prints a reproduction's progress `e` on stderr: its runs are Ray tasks if `ray`, else run
/// here `jobs` at a time.
fn print_event(e: Event, ray: bool, jobs: usize) {
    match e {
        Event::Skipped(what, why) => eprintln!("skipping {what}: {why}"),
        Event::Planned { done, todo } if ray => {
            eprintln!("{done} runs already finished, {todo} to run as Ray tasks")
        }
        Event::Planned { done, todo } => {
            eprintln!("{done} runs already finished, {todo} to run, {jobs} at a time")
        }
        Event::Finished {
            key,
            done,
            total,
            running,
            eta_seconds,
        } => eprintln!(
            "[{done}/{total} done, {running} running, {} remaining, ETA {:.0} s] finished {}",
            total - done - running,
            eta_seconds,
            key.label()
        ),
    }
}

/// `imitate reproduce offpolicy`: the off-policy comparison's runs (here, or one Ray task
/// each), then its report.
fn offpolicy(a: &Args) -> Result<()> {
    use imitate_experiments::offpolicy::{self, OffPolicyBudgets};
    let ray = a.executor == ExecutorArg::Ray;
    if let (true, Some(address)) = (ray, &a.address) {
        super::ray_executor::check_reachable(address)?;
    }
    let budgets = OffPolicyBudgets::load(&a.offpolicy_config)?;
    let jobs = a.jobs.unwrap_or_else(|| {
        std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1)
    });
    imitate_experiments::reproduce::check_counts(a.seeds, jobs)?;
    let sel = offpolicy::Selection {
        seeds: a.seeds,
        tasks: a.tasks.clone(),
        methods: a.methods.clone(),
    };
    sel.check(&budgets)?;
    let on_event = |e: Event| print_event(e, ray, jobs);
    let budget = a.budget.into();
    let into = || {
        format!(
            "reproducing the off-policy comparison into {}",
            a.out.display()
        )
    };
    let r = match (ray, a.address.clone()) {
        (true, Some(address)) => {
            // The tasks may run on any node, in any directory.
            let out = super::ray_executor::absolute(&a.out)?;
            let (todo, done) =
                offpolicy::prepare(&sel, budget, &out, &budgets, &on_event).with_context(into)?;
            let runs = super::ray_executor::offpolicy_runs(&todo, budget, &out, &budgets)?;
            let cluster = super::ray_executor::RayCluster {
                address,
                python: super::ray_executor::python(a.python.clone()),
            };
            let on_finished = |i: usize, p: super::ray_executor::Progress| {
                eprintln!(
                    "[{}/{} done, {} running, ETA {:.0} s] finished {}",
                    p.done, p.total, p.running, p.eta_seconds, runs[i].name
                )
            };
            super::ray_executor::run(&runs, done, &cluster, &on_finished).with_context(into)?;
            offpolicy::closing_report(&out, &budgets, budget).with_context(into)?
        }
        _ => offpolicy::reproduce(&sel, budget, jobs, &a.out, &budgets, &on_event)
            .with_context(into)?,
    };
    println!("{} finished runs; report in {}", r.runs, r.report.display());
    Ok(())
}
