//! A run's two clocks, carried across resumes through its checkpoint: wall time
//! ([`WALL_SECONDS`]) and the CPU time of the thread that trains it ([`CPU_SECONDS`]).
//!
//! Wall time counts whatever else the machine runs; CPU time is the run's own cost, what it
//! would take on a core of its own. It is the training thread's clock plus the CPU time of the
//! work it hands to the thread pool (`--threads 2`'s twin Q-networks:
//! [`imitate::nn::engine::handed_off_cpu_seconds`]); not in it are the pool's idle waiting, a
//! `gemm` product split across threads (only products of 2^26 multiply-adds or more, none of
//! the project's networks') and a Gymnasium vector environment's subprocesses. A run begun
//! before CPU time was logged keeps its metrics' columns: it goes on without one.

use cpu_time::ThreadTime;
use imitate::nn::engine::handed_off_cpu_seconds;
use serde_json::Value;
use std::time::Instant;

/// The metrics column (and checkpoint field) of a run's wall-clock seconds.
pub const WALL_SECONDS: &str = "wall_seconds";
/// The metrics column (and checkpoint field) of a run's training-thread CPU seconds.
pub const CPU_SECONDS: &str = "cpu_seconds";

/// The lines of a CSV (a run's `metrics.csv`, a results directory's `runs.csv`) without the
/// clock columns it has: what two runs of one seed agree on.
pub fn without_clocks(csv: &str) -> Vec<String> {
    let header: Vec<&str> = csv.lines().next().unwrap_or_default().split(',').collect();
    let keep: Vec<bool> = header
        .iter()
        .map(|h| *h != WALL_SECONDS && *h != CPU_SECONDS)
        .collect();
    csv.lines()
        .map(|l| {
            let cells = l.split(',').enumerate();
            let kept: Vec<&str> = cells
                .filter(|(i, _)| keep.get(*i).copied().unwrap_or(true))
                .map(|(_, c)| c)
                .collect();
            kept.join(",")
        })
        .collect()
}

/// What a run took: its wall-clock seconds and its training thread's CPU seconds (`None` for a
/// run that does not log them, or where the clock could not be read).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Spent {
    /// Wall-clock seconds.
    pub wall_seconds: f64,
    /// CPU seconds.
    pub cpu_seconds: Option<f64>,
}

/// The clocks of one invocation of a run: started now, on the thread that trains it, from the
/// totals its checkpoint saved.
pub struct Clocks {
    wall_before: f64,
    start: Instant,
    /// The CPU seconds before this invocation and the thread's clock at its start (`None`
    /// where the clock cannot be read), if the run logs CPU time.
    cpu: Option<(f64, Option<ThreadTime>)>,
    /// The thread's [`handed_off_cpu_seconds`] at the start.
    handed_off: f64,
}

impl Clocks {
    /// The clocks of a new run (`state` `None`) or of one resumed from a checkpoint's `state`;
    /// a resumed run logs CPU time only if its checkpoint has it.
    pub fn start(state: Option<&Value>) -> Self {
        // A field saved as null was unreadable then (JSON has no NaN): it stays NaN.
        let cpu_before = match state {
            None => Some(0.0),
            Some(s) => s.get(CPU_SECONDS).map(|v| v.as_f64().unwrap_or(f64::NAN)),
        };
        let wall_before = state.and_then(|s| s.get(WALL_SECONDS)?.as_f64());
        Self {
            wall_before: wall_before.unwrap_or(0.0),
            start: Instant::now(),
            cpu: cpu_before.map(|c| (c, ThreadTime::try_now().ok())),
            handed_off: handed_off_cpu_seconds(),
        }
    }

    /// Wall-clock seconds of the run so far.
    pub fn wall(&self) -> f64 {
        self.wall_before + self.start.elapsed().as_secs_f64()
    }

    /// What the run has taken so far.
    pub fn spent(&self) -> Spent {
        Spent {
            wall_seconds: self.wall(),
            cpu_seconds: self.cpu().filter(|c| !c.is_nan()),
        }
    }

    /// CPU seconds of the run so far, with the pool's work on its behalf: `None` if it does not
    /// log them, NaN if this thread's clock (or a pool thread's) cannot be read.
    pub fn cpu(&self) -> Option<f64> {
        let pool = handed_off_cpu_seconds() - self.handed_off;
        self.cpu.as_ref().map(|(before, start)| match start {
            Some(t) => t
                .try_elapsed()
                .map_or(f64::NAN, |d| before + d.as_secs_f64() + pool),
            None => f64::NAN,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    /// Busy work until this thread has used `ms` milliseconds of CPU.
    fn spin(ms: u64) -> u64 {
        let t = ThreadTime::now();
        let mut x = 1u64;
        while t.elapsed().as_millis() < u128::from(ms) {
            x = x.wrapping_mul(6364136223846793005).wrapping_add(1);
        }
        x
    }

    #[test]
    fn a_new_run_counts_its_threads_cpu_time_and_not_its_sleep() {
        let c = Clocks::start(None);
        std::hint::black_box(spin(60));
        std::thread::sleep(std::time::Duration::from_millis(200));
        let (wall, cpu) = (c.wall(), c.cpu().expect("logged"));
        assert!(wall >= 0.26, "{wall}");
        assert!((0.06..0.2).contains(&cpu), "cpu {cpu}, wall {wall}");
    }

    /// SAC's twin Q-networks on the pool (`--threads 2`) run on other threads while the
    /// training thread waits: their CPU time is the run's.
    #[test]
    fn work_handed_to_the_pool_is_the_runs() {
        let (cpu, own) = std::thread::spawn(|| {
            let c = Clocks::start(None);
            let own = ThreadTime::now();
            imitate::nn::engine::join(|| spin(60), || spin(60));
            (c.cpu().expect("logged"), own.elapsed().as_secs_f64())
        })
        .join()
        .expect("the run's thread");
        assert!(own < 0.05, "the training thread itself used {own} s");
        assert!((0.12..0.5).contains(&cpu), "cpu {cpu}");
    }

    #[test]
    fn a_resumed_run_goes_on_from_its_saved_totals() {
        let state = json!({ "wall_seconds": 100.0, "cpu_seconds": 40.0 });
        let c = Clocks::start(Some(&state));
        assert!(c.wall() >= 100.0 && c.wall() < 101.0);
        let cpu = c.cpu().expect("logged");
        assert!((40.0..41.0).contains(&cpu), "{cpu}");
    }

    #[test]
    fn without_clocks_drops_both_clock_columns_and_nothing_else() {
        let csv = "iteration,env_steps,wall_seconds,cpu_seconds,loss\n1,10,0.5,0.25,2\n2,20,1,,3\n";
        assert_eq!(
            without_clocks(csv),
            ["iteration,env_steps,loss", "1,10,2", "2,20,3"]
        );
        let runs = "task,wall_seconds,commit\nCartPole-v1,3.5,abc\n";
        assert_eq!(without_clocks(runs), ["task,commit", "CartPole-v1,abc"]);
        assert_eq!(without_clocks("a,b\n1,2\n"), ["a,b", "1,2"]);
    }

    /// A CPU total saved unreadable (null) stays unreadable, and the run keeps its column.
    #[test]
    fn an_unreadable_total_stays_unreadable() {
        let c = Clocks::start(Some(&json!({ "wall_seconds": 1.0, "cpu_seconds": null })));
        assert!(c.cpu().expect("logged").is_nan());
    }

    /// A run begun before CPU time was logged has neither the checkpoint field nor the
    /// metrics column; it goes on without.
    #[test]
    fn a_run_begun_without_cpu_time_goes_on_without() {
        let state = json!({ "iteration": 3, "wall_seconds": 7.5 });
        let c = Clocks::start(Some(&state));
        assert_eq!(c.cpu(), None);
        assert!(c.wall() >= 7.5);
    }
}
