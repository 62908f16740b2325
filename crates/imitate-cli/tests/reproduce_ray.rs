//! `imitate reproduce --executor ray` on a local Ray cluster (a head node this test starts and
//! stops): the same runs as the local executor, a failed run reported by its key, and reruns that
//! resume; and bad input refused before any work.

use std::fs::File;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn python() -> PathBuf {
    root().join(".venv/bin/python")
}

/// A port nothing listens on (the OS's pick, closed again).
fn free_port() -> u16 {
    let l = std::net::TcpListener::bind("127.0.0.1:0").expect("bind");
    l.local_addr().expect("addr").port()
}

/// A Ray head node on this machine (`ray start --head --block`), stopped when dropped, also when
/// the test fails.
struct RayHead {
    child: Child,
    address: String,
    _tmp: tempfile::TempDir,
}

impl RayHead {
    fn start() -> Self {
        let tmp = tempfile::tempdir().expect("tmp");
        let port = free_port();
        let log = tmp.path().join("ray-start.log");
        let t = Instant::now();
        let child = Command::new(root().join(".venv/bin/ray"))
            .args(["start", "--head", "--block", "--num-cpus", "2"])
            .args(["--include-dashboard=false", "--disable-usage-stats"])
            .arg(format!("--port={port}"))
            .arg(format!("--dashboard-agent-listen-port={}", free_port()))
            .arg("--temp-dir")
            .arg(tmp.path().join("ray"))
            // Whatever token a ~/.ray of this machine holds: this cluster and its driver agree.
            .env("RAY_AUTH_MODE", "disabled")
            .stdin(Stdio::null())
            .stdout(File::create(&log).expect("log"))
            .stderr(File::create(&log).expect("log"))
            .spawn()
            .expect("ray start");
        let mut head = RayHead {
            child,
            address: format!("127.0.0.1:{port}"),
            _tmp: tmp,
        };
        loop {
            let text = std::fs::read_to_string(&log).unwrap_or_default();
            if text.contains("Ray runtime started") {
                break;
            }
            let exited = head.child.try_wait().expect("try_wait");
            assert!(
                exited.is_none() && t.elapsed() < Duration::from_secs(120),
                "ray start failed or took over 120 s:\n{text}"
            );
            std::thread::sleep(Duration::from_millis(200));
        }
        eprintln!("Ray head started in {:.1} s", t.elapsed().as_secs_f64());
        head
    }
}

impl Drop for RayHead {
    /// SIGTERM: `ray start --block` stops the processes it started (SIGKILL would leave some).
    fn drop(&mut self) {
        let pid = self.child.id().to_string();
        let _ = Command::new("kill").args(["-TERM", &pid]).status();
        let t = Instant::now();
        while t.elapsed() < Duration::from_secs(30) {
            if let Ok(Some(_)) = self.child.try_wait() {
                return;
            }
            std::thread::sleep(Duration::from_millis(200));
        }
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// `imitate reproduce fig7 --budget quick --seeds 2 --baseline paper` with `extra` flags, on the
/// CartPole-only budgets file `budgets` (fig7's MuJoCo tasks are left out: no budget): BC, GAIL,
/// GAIL-norm and AIRL, 2 seeds.
fn reproduce(budgets: &Path, out: &Path, extra: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_imitate"))
        .current_dir(root())
        .args([
            "reproduce",
            "fig7",
            "--budget",
            "quick",
            "--seeds",
            "2",
            "--baseline",
            "paper",
        ])
        .arg("--config")
        .arg(budgets)
        .arg("--out")
        .arg(out)
        .args(extra)
        .env("IMITATE_NO_PROGRESS", "1")
        .env("RAY_AUTH_MODE", "disabled")
        .output()
        .expect("run imitate")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn ok(o: &Output) -> String {
    let err = stderr(o);
    assert!(o.status.success(), "{err}");
    err
}

/// The error of a run that must fail with exit status 1 (an error, not a crash).
fn fails(o: &Output) -> String {
    let err = stderr(o);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.contains("error: ") && !err.contains("panicked"),
        "{err}"
    );
    err
}

/// The CartPole-v1 entry of the committed budgets file, alone, its expert path absolute.
fn cartpole_budgets(dir: &Path) -> PathBuf {
    let path = dir.join("budgets.toml");
    let expert = root().join("experts/CartPole-v1");
    let text = format!(
        "[tasks.\"CartPole-v1\"]\nexpert = \"{}\"\npreset = \"default\"\nfull = 200_000\n\
         quick = 10_240\neval_episodes = 50\n",
        expert.display()
    );
    // The same budget as the committed file's, which the other reproduce tests use.
    let committed = std::fs::read_to_string(root().join("experiments/budgets.toml")).expect("r");
    assert!(committed.contains("quick = 10_240\neval_episodes = 50"));
    std::fs::write(&path, text).expect("write budgets");
    path
}

const RUNS: [(&str, u64); 6] = [
    ("bc", 0),
    ("bc", 1),
    ("gail", 0),
    ("gail", 1),
    ("gail-norm", 0),
    ("gail-norm", 1),
];

fn run_dir(out: &Path, method: &str, seed: u64) -> PathBuf {
    out.join(format!("runs/CartPole-v1/{method}/quick-seed{seed}"))
}

/// A CSV without its clock columns (wall and CPU seconds), those it has: the only ones that
/// depend on the clock (BC's epochs have none).
fn without_clock_columns(path: &Path) -> Vec<String> {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    imitate_experiments::clocks::without_clocks(&text)
}

/// Everything of a run that the seed fixes: its metrics but the clocks, its final policy's
/// weights, its `policy.json` (evaluation, steps) but its wall and CPU time, its `config.json`; the
/// results directory's path in them (where the demonstrations are) written `OUT`.
fn deterministic(out: &Path, method: &str, seed: u64) -> (Vec<String>, Vec<u8>, String, String) {
    deterministic_in(&run_dir(out, method, seed), out)
}

/// [`deterministic`] of the run in `dir` under the results directory `out`; the repository's
/// absolute path (where an expert was found) dropped too.
fn deterministic_in(dir: &Path, out: &Path) -> (Vec<String>, Vec<u8>, String, String) {
    let repo = format!("{}/", root().canonicalize().expect("root").display());
    let metrics = without_clock_columns(&dir.join("metrics.csv"));
    let weights = std::fs::read(dir.join("policy.safetensors")).expect("policy.safetensors");
    let json = |f: &str| {
        let text = std::fs::read_to_string(dir.join(f)).expect("json");
        let text = text
            .replace(&out.display().to_string(), "OUT")
            .replace(&repo, "");
        let mut v: serde_json::Value = serde_json::from_str(&text).expect("json");
        let fields = v.as_object_mut().expect("object");
        for clock in ["wall_seconds", "cpu_seconds"] {
            fields.remove(clock);
        }
        v.to_string()
    };
    (metrics, weights, json("policy.json"), json("config.json"))
}

fn mtime(p: &Path) -> std::time::SystemTime {
    std::fs::metadata(p)
        .and_then(|m| m.modified())
        .expect("mtime")
}

#[test]
fn bad_executor_flags_and_an_unreachable_cluster_are_refused_before_any_work() {
    let tmp = tempfile::tempdir().expect("tmp");
    let budgets = cartpole_budgets(tmp.path());
    let out = tmp.path().join("results");
    let err = fails(&reproduce(&budgets, &out, &["--executor", "ray"]));
    assert!(
        err.contains("--executor ray needs --address HOST:PORT"),
        "{err}"
    );
    let err = fails(&reproduce(&budgets, &out, &["--address", "127.0.0.1:6379"]));
    assert!(
        err.contains("--address and --python are for --executor ray"),
        "{err}"
    );
    let ray = ["--executor", "ray", "--address"];
    let err = fails(&reproduce(
        &budgets,
        &out,
        &[&ray[..], &["127.0.0.1:6379", "--jobs", "2"]].concat(),
    ));
    assert!(err.contains("--jobs is the local executor's"), "{err}");
    let err = fails(&reproduce(
        &budgets,
        &out,
        &[&ray[..], &["no-port"]].concat(),
    ));
    assert!(
        err.contains("--address `no-port`: expected HOST:PORT"),
        "{err}"
    );
    // Nothing listens there: refused at once, not after ray.init's minutes of retries.
    let address = format!("127.0.0.1:{}", free_port());
    let t = Instant::now();
    let err = fails(&reproduce(
        &budgets,
        &out,
        &[&ray[..], &[&address]].concat(),
    ));
    assert!(t.elapsed() < Duration::from_secs(15), "{:?}", t.elapsed());
    assert!(
        err.contains(&format!("cannot reach the Ray cluster at {address}")),
        "{err}"
    );
    assert!(
        !out.exists(),
        "nothing is created before the flags are checked"
    );
}

#[test]
fn ray_executor_runs_what_the_local_executor_runs_and_resumes() {
    let probe = Command::new(python()).args(["-c", "import ray"]).output();
    if !probe.is_ok_and(|o| o.status.success()) {
        eprintln!(
            "SKIPPED: {} cannot import ray (pip install -r python/requirements-test.txt)",
            python().display()
        );
        return;
    }
    let t = Instant::now();
    let tmp = tempfile::tempdir().expect("tmp");
    let budgets = cartpole_budgets(tmp.path());
    let (local, ray_out) = (tmp.path().join("local"), tmp.path().join("ray"));
    ok(&reproduce(&budgets, &local, &["--jobs", "2"]));
    eprintln!("local executor: {:.1} s", t.elapsed().as_secs_f64());

    let head = RayHead::start();
    let py = python().display().to_string();
    let flags = [
        "--executor",
        "ray",
        "--address",
        &head.address,
        "--python",
        &py,
    ];
    let ray = || reproduce(&budgets, &ray_out, &flags);

    // A run that another process holds fails, reported by its key; the others finish.
    let held = run_dir(&ray_out, "gail", 1);
    std::fs::create_dir_all(&held).expect("mkdir");
    let lock = File::create(held.join(".lock")).expect("lock file");
    lock.lock().expect("lock");
    let t_ray = Instant::now();
    let err = fails(&ray());
    eprintln!(
        "Ray executor, 8 runs: {:.1} s",
        t_ray.elapsed().as_secs_f64()
    );
    assert!(
        err.contains("0 runs already finished, 8 to run as Ray tasks"),
        "{err}"
    );
    assert!(
        err.contains("connected to the Ray cluster at 127.0.0.1:"),
        "{err}"
    );
    assert!(
        err.contains("FAILED CartPole-v1 gail seed 1 (paper baseline) on "),
        "{err}"
    );
    assert!(
        err.contains("is in use by another imitate process"),
        "{err}"
    );
    assert!(
        err.contains("1 of 8 runs failed on the Ray cluster (the first: CartPole-v1 gail seed 1"),
        "{err}"
    );
    assert!(
        err.contains("finished CartPole-v1 gail-norm seed 1"),
        "{err}"
    );
    drop(lock);

    // The rerun does only that run; then everything is what the local executor made.
    let err = ok(&ray());
    assert!(
        err.contains("7 runs already finished, 1 to run as Ray tasks"),
        "{err}"
    );
    assert!(err.contains("[8/8 done, 0 running"), "{err}");
    for (method, seed) in RUNS {
        assert!(
            deterministic(&local, method, seed) == deterministic(&ray_out, method, seed),
            "{method} seed {seed} differs between the local and the Ray executor"
        );
    }
    assert_eq!(
        without_clock_columns(&local.join("runs.csv")),
        without_clock_columns(&ray_out.join("runs.csv"))
    );
    let report = std::fs::read_to_string(ray_out.join("REPORT.md")).expect("REPORT.md");
    assert!(report.contains("## fig7"), "{report}");
    let commands = std::fs::read_to_string(ray_out.join("COMMAND")).expect("COMMAND");
    assert!(
        commands.contains("imitate reproduce fig7 --seeds 2 --budget quick --baseline paper --executor ray --out "),
        "{commands}"
    );

    // Everything finished: a rerun through Ray recomputes nothing.
    let metrics = run_dir(&ray_out, "gail", 0).join("metrics.csv");
    let before = mtime(&metrics);
    let err = ok(&ray());
    assert!(err.contains("8 runs already finished, 0 to run"), "{err}");
    assert!(
        !err.contains("connected to the Ray cluster"),
        "no cluster needed: {err}"
    );
    assert_eq!(mtime(&metrics), before);

    // A run stopped after training (no final evaluation) resumes from its checkpoint.
    let unfinished = run_dir(&ray_out, "gail-norm", 0);
    std::fs::remove_file(unfinished.join("policy.json")).expect("rm");
    let err = ok(&ray());
    assert!(err.contains("7 runs already finished, 1 to run"), "{err}");
    assert!(
        deterministic(&local, "gail-norm", 0) == deterministic(&ray_out, "gail-norm", 0),
        "the resumed run differs"
    );
    assert_eq!(mtime(&metrics), before);
    offpolicy_on_ray(&head, tmp.path());
    drop(head);
    eprintln!("whole test: {:.1} s", t.elapsed().as_secs_f64());
}

/// `imitate reproduce offpolicy` through Ray makes what its local executor makes (BC and DAC at
/// quick budgets on LunarLanderContinuous-v3), with the budgets file's expert path relative to
/// the repository (the Ray tasks run elsewhere), and its report.
fn offpolicy_on_ray(head: &RayHead, tmp: &Path) {
    let t = Instant::now();
    let config = tmp.join("offpolicy.toml");
    std::fs::write(
        &config,
        "[tasks.\"LunarLanderContinuous-v3\"]\nexpert = \"experts/LunarLanderContinuous-v3\"\n\
         gail_preset = \"lunar\"\neval_episodes = 2\nfull = { off_policy = 300_000, gail = \
         2_000_000, dagger_rounds = 20, dagger_round_steps = 5_000 }\nquick = { off_policy = \
         600, learning_starts = 200, gail = 2_048, dagger_rounds = 1, dagger_round_steps = 300 \
         }\n",
    )
    .expect("write");
    let py = python().display().to_string();
    let run = |out: &Path, extra: &[&str]| {
        Command::new(env!("CARGO_BIN_EXE_imitate"))
            .current_dir(root())
            .args([
                "reproduce",
                "offpolicy",
                "--budget",
                "quick",
                "--seeds",
                "1",
            ])
            .args(["--methods", "bc,dac", "--offpolicy-config"])
            .arg(&config)
            .arg("--out")
            .arg(out)
            .args(extra)
            .env("IMITATE_NO_PROGRESS", "1")
            .env("RAY_AUTH_MODE", "disabled")
            .output()
            .expect("run imitate")
    };
    let (local, ray) = (tmp.join("off-local"), tmp.join("off-ray"));
    ok(&run(&local, &["--jobs", "2"]));
    let flags = [
        "--executor",
        "ray",
        "--address",
        &head.address,
        "--python",
        &py,
    ];
    let err = ok(&run(&ray, &flags));
    assert!(
        err.contains("0 runs already finished, 2 to run as Ray tasks"),
        "{err}"
    );
    assert!(
        err.contains("finished LunarLanderContinuous-v3 dac seed 0"),
        "{err}"
    );
    for method in ["bc", "dac"] {
        let dir = |out: &Path| {
            out.join("offpolicy/LunarLanderContinuous-v3")
                .join(method)
                .join("quick-seed0")
        };
        assert!(
            deterministic_in(&dir(&local), &local) == deterministic_in(&dir(&ray), &ray),
            "{method} differs between the local and the Ray executor"
        );
    }
    let report = std::fs::read_to_string(ray.join("offpolicy/REPORT.md")).expect("report");
    assert!(report.contains("| dac | 0 | "), "{report}");
    let err = ok(&run(&ray, &flags));
    assert!(err.contains("2 runs already finished, 0 to run"), "{err}");
    eprintln!(
        "off-policy comparison, local and Ray: {:.1} s",
        t.elapsed().as_secs_f64()
    );
}
