//! `imitate reproduce --executor ray` (the paper's figures, and `offpolicy`): the runs still to
//! do, one Ray task each, on an existing Ray cluster.
//!
//! Planning, the demonstrations, the results directory's lock and the report stay here; the
//! runs go to a small Python driver (`python/imitate/ray_executor.py`, embedded in the binary),
//! which connects to the cluster and submits one task (1 CPU) per run. Each task runs
//! `imitate reproduce-run` or `imitate reproduce-offpolicy-run` (this binary, by its absolute
//! path; the experts' paths made absolute too) on whichever node it lands, into
//! the results directory (absolute too): on a multi-node cluster both must be on a file system
//! every node shares, at the same path. A failed run is reported with its key and the end of its
//! stderr, and the other runs go on; a rerun skips finished runs and resumes partial ones from
//! their checkpoints, as the local executor does.

use anyhow::{bail, Context, Result};
use imitate_experiments::layout::{Budget, Budgets};
use imitate_experiments::offpolicy::{OffPolicyBudgets, OffPolicyKey};
use imitate_experiments::reproduce::{eta_seconds, Plan};
use serde_json::{json, Value};
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

/// The driver, embedded so that the binary needs no repository at run time.
const DRIVER: &str = include_str!("../../../../python/imitate/ray_executor.py");
/// What starts each report line of the driver on its stdout.
const PREFIX: &str = "@imitate ";
/// How long connecting to the cluster may take.
const CONNECT_TIMEOUT_S: f64 = 30.0;
/// How long the head's port may take to accept a TCP connection.
const REACH_TIMEOUT: std::time::Duration = std::time::Duration::from_secs(10);

/// Where the Ray executor runs.
pub struct RayCluster {
    /// The cluster's address (`HOST:PORT` of its head's GCS, `auto`, `ray://HOST:PORT`).
    pub address: String,
    /// The Python that runs the driver (it must import `ray`).
    pub python: PathBuf,
}

/// The Python of `--python`, else `IMITATE_PYTHON`, else `python3`.
pub fn python(flag: Option<PathBuf>) -> PathBuf {
    flag.or_else(|| std::env::var_os("IMITATE_PYTHON").map(PathBuf::from))
        .unwrap_or_else(|| PathBuf::from("python3"))
}

/// Refuses, in seconds, an address whose head accepts no TCP connection (`ray.init` would wait
/// minutes on it) before any work; `auto` (the cluster this machine's `ray start` started) is
/// left to Ray.
pub fn check_reachable(address: &str) -> Result<()> {
    use std::net::{TcpStream, ToSocketAddrs};
    if address == "auto" {
        return Ok(());
    }
    let host_port = address.strip_prefix("ray://").unwrap_or(address);
    let Some((host, port)) = host_port.rsplit_once(':').and_then(|(h, p)| {
        Some((
            h.trim_start_matches('[').trim_end_matches(']'),
            p.parse::<u16>().ok()?,
        ))
    }) else {
        bail!("--address `{address}`: expected HOST:PORT, the Ray head's port (6379 unless `ray start --head --port` chose another)");
    };
    let unreachable = |why: String| {
        anyhow::anyhow!(
            "cannot reach the Ray cluster at {address} ({why}); is its head running (`ray start \
             --head --port PORT`) and the address right?"
        )
    };
    let addrs: Vec<_> = (host, port)
        .to_socket_addrs()
        .map_err(|e| unreachable(e.to_string()))?
        .collect();
    let mut last = String::from("no address");
    for a in addrs {
        match TcpStream::connect_timeout(&a, REACH_TIMEOUT) {
            Ok(_) => return Ok(()),
            Err(e) => last = e.to_string(),
        }
    }
    Err(unreachable(last))
}

/// One run for the cluster: its name in reports and the command line it runs.
pub struct RayRun {
    /// `CartPole-v1 gail seed 0 (paper)`.
    pub name: String,
    /// This binary's absolute path, its global flags, then the hidden subcommand and its flags.
    pub argv: Vec<String>,
}

/// Where a Ray reproduction stands when a run finishes.
pub struct Progress {
    /// Runs finished so far, including those finished before.
    pub done: usize,
    /// All runs of the plan.
    pub total: usize,
    /// Running now.
    pub running: usize,
    /// Estimated seconds until the plan is done.
    pub eta_seconds: f64,
}

/// The command line's start for a run of `subcommand`: this binary (absolute), the kernel path
/// and the threads of this process.
pub fn argv_of(subcommand: &str) -> Result<Vec<String>> {
    let exe = std::env::current_exe().context("this binary's path, for the Ray tasks")?;
    Ok(vec![
        exe.display().to_string(),
        "--kernels".into(),
        imitate::nn::kernel_path()?.name().into(),
        "--threads".into(),
        imitate::nn::engine::threads().to_string(),
        subcommand.into(),
    ])
}

/// Runs `runs` on `cluster`, one task each, `done_before` of the plan's runs being finished
/// already; `on_finished(i, progress)` as run `i` finishes; fails naming the runs that failed.
pub fn run(
    runs: &[RayRun],
    done_before: usize,
    cluster: &RayCluster,
    on_finished: &dyn Fn(usize, Progress),
) -> Result<()> {
    if runs.is_empty() {
        return Ok(());
    }
    let spec = spec(runs, &cluster.address);
    let dir = tempfile::tempdir().context("a temporary directory for the Ray driver")?;
    let (script, spec_path) = (
        dir.path().join("ray_executor.py"),
        dir.path().join("spec.json"),
    );
    std::fs::write(&script, DRIVER).with_context(|| format!("writing {}", script.display()))?;
    std::fs::write(&spec_path, spec.to_string())
        .with_context(|| format!("writing {}", spec_path.display()))?;
    let mut child = Command::new(&cluster.python)
        .arg(&script)
        .arg(&spec_path)
        // Kept open while this process lives: the driver stops once it closes.
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit())
        .spawn()
        .with_context(|| {
            format!(
                "cannot run Python `{}` for the Ray executor; name one that has ray with \
                 --python or IMITATE_PYTHON",
                cluster.python.display()
            )
        })?;
    let _stdin = child.stdin.take();
    let stdout = child.stdout.take().context("the Ray driver's stdout")?;
    let mut tally = Tally {
        total: done_before + runs.len(),
        done: done_before,
        left: runs.len(),
        cpus: 1,
        durations: Vec::new(),
        failed: Vec::new(),
        error: None,
    };
    for line in BufReader::new(stdout).lines() {
        let line = line.context("reading the Ray driver's output")?;
        match line.strip_prefix(PREFIX) {
            Some(report) => tally.report(report, runs, &cluster.address, on_finished),
            // Something else printed on stdout (Ray, a library): passed on.
            None => eprintln!("{line}"),
        }
    }
    let status = child.wait().context("waiting for the Ray driver")?;
    if let Some(message) = tally.error {
        bail!("{message}");
    }
    if status.code() == Some(130) {
        bail!("interrupted; `imitate reproduce` again resumes the runs that did not finish");
    }
    if !status.success() {
        bail!(
            "the Ray driver ({}) failed: {status}",
            cluster.python.display()
        );
    }
    if let Some((name, why)) = tally.failed.first() {
        bail!(
            "{} of {} runs failed on the Ray cluster (the first: {name}: {why}); `imitate \
             reproduce` again resumes them",
            tally.failed.len(),
            runs.len(),
        );
    }
    if tally.left > 0 {
        bail!("the Ray driver stopped with {} runs not done", tally.left);
    }
    Ok(())
}

/// One run's command line: this binary running `subcommand` on `task`, `method` and `seed`
/// at `budget` into `out`, with the task's budget entry as JSON and this commit.
struct RunLine<'a> {
    subcommand: &'a str,
    out: &'a Path,
    budget: Budget,
    task: &'a str,
    method: imitate::imitation::Method,
    seed: u64,
    task_budget: String,
    commit: &'a str,
}

impl RunLine<'_> {
    fn argv(self) -> Result<Vec<String>> {
        let mut argv = argv_of(self.subcommand)?;
        argv.extend([
            "--out".into(),
            self.out.display().to_string(),
            "--budget".into(),
            self.budget.name().into(),
            "--task".into(),
            self.task.into(),
            "--method".into(),
            self.method.name().into(),
            "--seed".into(),
            self.seed.to_string(),
            "--task-budget".into(),
            self.task_budget,
            "--commit".into(),
            self.commit.into(),
        ]);
        Ok(argv)
    }
}

/// The runs of `plan` still to do at `budget` into `out` (absolute), as `imitate
/// reproduce-run` command lines, in `plan.todo`'s order.
pub fn paper_runs(
    plan: &Plan,
    budget: Budget,
    out: &Path,
    budgets: &Budgets,
) -> Result<Vec<RayRun>> {
    let commit = imitate_experiments::layout::commit();
    let mut runs = Vec::with_capacity(plan.todo.len());
    for key in &plan.todo {
        let mut task = budgets.tasks[&key.task].clone();
        task.expert = absolute(&task.expert)?;
        let mut argv = RunLine {
            subcommand: "reproduce-run",
            out,
            budget,
            task: &key.task,
            method: key.method,
            seed: key.seed,
            task_budget: serde_json::to_string(&task)?,
            commit: &commit,
        }
        .argv()?;
        argv.extend(["--baseline".into(), key.baseline.name().into()]);
        runs.push(RayRun {
            name: key.label(),
            argv,
        });
    }
    Ok(runs)
}

/// The off-policy comparison's runs `todo` at `budget` into `out` (absolute), as `imitate
/// reproduce-offpolicy-run` command lines, in `todo`'s order.
pub fn offpolicy_runs(
    todo: &[OffPolicyKey],
    budget: Budget,
    out: &Path,
    budgets: &OffPolicyBudgets,
) -> Result<Vec<RayRun>> {
    let commit = imitate_experiments::layout::commit();
    let mut runs = Vec::with_capacity(todo.len());
    for key in todo {
        let mut task = budgets.tasks[&key.task].clone();
        task.expert = absolute(&task.expert)?;
        let argv = RunLine {
            subcommand: "reproduce-offpolicy-run",
            out,
            budget,
            task: &key.task,
            method: key.method,
            seed: key.seed,
            task_budget: serde_json::to_string(&task)?,
            commit: &commit,
        }
        .argv()?;
        runs.push(RayRun {
            name: key.label(),
            argv,
        });
    }
    Ok(runs)
}

/// `path` made absolute against this process's directory: a task runs in another.
pub fn absolute(path: &Path) -> Result<PathBuf> {
    std::path::absolute(path).with_context(|| format!("the absolute path of {}", path.display()))
}

/// The driver's input: the cluster, and each run's command line.
fn spec(runs: &[RayRun], address: &str) -> Value {
    let threads = imitate::nn::engine::threads();
    let runs: Vec<Value> = runs
        .iter()
        .map(|r| json!({"argv": r.argv, "cpus": threads, "name": format!("imitate {}", r.name)}))
        .collect();
    // The runs see this process's IMITATE_* variables (MuJoCo's assets, the cache directory,
    // the log filter) and its RAYON_NUM_THREADS, whatever the Ray workers' environment.
    let env: serde_json::Map<String, Value> = std::env::vars()
        .filter(|(k, _)| k.starts_with("IMITATE_") || k == "RAYON_NUM_THREADS")
        .map(|(k, v)| (k, Value::String(v)))
        .collect();
    json!({
        "address": address,
        "connect_timeout_s": CONNECT_TIMEOUT_S,
        "env": env,
        "runs": runs,
    })
}

/// What the driver has reported so far.
struct Tally {
    total: usize,
    done: usize,
    /// Runs submitted that neither finished nor failed yet.
    left: usize,
    cpus: usize,
    durations: Vec<f64>,
    /// Each failed run's name and status.
    failed: Vec<(String, String)>,
    error: Option<String>,
}

impl Tally {
    /// Takes in one report line of the driver (JSON after the prefix).
    fn report(
        &mut self,
        report: &str,
        runs: &[RayRun],
        address: &str,
        on_finished: &dyn Fn(usize, Progress),
    ) {
        let Ok(r) = serde_json::from_str::<Value>(report) else {
            eprintln!("(unreadable report of the Ray driver: {report})");
            return;
        };
        let index = r["run"]
            .as_u64()
            .map(|i| i as usize)
            .filter(|&i| i < runs.len());
        let node = r["node"].as_str().unwrap_or("?");
        match (r["event"].as_str(), index) {
            (Some("connected"), _) => {
                self.cpus = (r["cpus"].as_f64().unwrap_or(1.0) as usize).max(1);
                eprintln!(
                    "connected to the Ray cluster at {address}: {} nodes, {} CPUs",
                    r["nodes"], self.cpus
                );
            }
            (Some("finished"), Some(i)) => {
                self.done += 1;
                self.left = self.left.saturating_sub(1);
                self.durations.push(r["seconds"].as_f64().unwrap_or(0.0));
                on_finished(
                    i,
                    Progress {
                        done: self.done,
                        total: self.total,
                        running: self.left.min(self.cpus),
                        eta_seconds: eta_seconds(&self.durations, self.left, self.cpus),
                    },
                );
            }
            (Some("failed"), Some(i)) => {
                self.left = self.left.saturating_sub(1);
                let status = r["status"].as_str().unwrap_or("failed").to_string();
                let stderr = r["stderr"].as_str().unwrap_or("").trim_end();
                eprintln!(
                    "FAILED {} on {node} ({status}); its stderr ends:",
                    runs[i].name
                );
                for l in stderr.lines() {
                    eprintln!("    {l}");
                }
                self.failed.push((runs[i].name.clone(), status));
            }
            (Some("error"), _) => {
                self.error = Some(
                    r["message"]
                        .as_str()
                        .unwrap_or("the Ray driver failed")
                        .into(),
                );
            }
            _ => eprintln!("(unexpected report of the Ray driver: {report})"),
        }
    }
}
