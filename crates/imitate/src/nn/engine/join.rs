//! Two pieces of work side by side on the global thread pool, with the CPU time they take on
//! other threads credited to the thread that handed them out.
//!
//! A run's CPU clock is its training thread's (`imitate-experiments`' `clocks`). Called from a
//! thread outside the pool, `rayon::join` runs both halves on the pool's threads while the
//! caller blocks, so with `--threads 2` that clock would miss SAC's twin Q-networks, most of
//! its work. [`join`] times each half on the thread that ran it and adds the time of the halves
//! that ran elsewhere to [`handed_off_cpu_seconds`] of the calling thread; a half that ran on
//! the caller (a caller inside the pool) is already on its clock and is not added again.

use cpu_time::ThreadTime;
use std::cell::Cell;
use std::thread::{self, ThreadId};

thread_local! {
    /// CPU seconds other threads have spent on this thread's [`join`]s (NaN once one of their
    /// clocks could not be read).
    static HANDED_OFF: Cell<f64> = const { Cell::new(0.0) };
}

/// CPU seconds that other threads have spent, since this thread began, on the work it handed
/// them through [`join`]: add the change over a span to this thread's own CPU time for what
/// the span cost. NaN if one of those threads' clocks could not be read.
pub fn handed_off_cpu_seconds() -> f64 {
    HANDED_OFF.with(Cell::get)
}

/// `(a(), b())`, run side by side on the global pool ([`rayon::join`]), the CPU time of each
/// half that ran on another thread credited to this one ([`handed_off_cpu_seconds`]).
pub fn join<A, B, RA, RB>(a: A, b: B) -> (RA, RB)
where
    A: FnOnce() -> RA + Send,
    B: FnOnce() -> RB + Send,
    RA: Send,
    RB: Send,
{
    let caller = thread::current().id();
    let ((ra, ca), (rb, cb)) = rayon::join(|| away(caller, a), || away(caller, b));
    HANDED_OFF.with(|h| h.set(h.get() + ca + cb));
    (ra, rb)
}

/// `f()` and, if it ran on a thread other than `caller`, the CPU seconds it took there (NaN if
/// that thread's clock could not be read); 0 if it ran on `caller`.
fn away<R>(caller: ThreadId, f: impl FnOnce() -> R) -> (R, f64) {
    if thread::current().id() == caller {
        return (f(), 0.0);
    }
    let start = ThreadTime::try_now();
    let r = f();
    let secs = start
        .and_then(|t| t.try_elapsed())
        .map_or(f64::NAN, |d| d.as_secs_f64());
    (r, secs)
}

#[cfg(test)]
mod tests {
    use super::*;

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
    fn work_on_the_pool_is_credited_to_the_caller() {
        // A fresh thread, outside every pool: both halves run on pool threads.
        let (credited, own) = thread::spawn(|| {
            let own = ThreadTime::now();
            let before = handed_off_cpu_seconds();
            let (x, y) = join(|| spin(60), || spin(60));
            assert_ne!(x, 0);
            assert_ne!(y, 0);
            (
                handed_off_cpu_seconds() - before,
                own.elapsed().as_secs_f64(),
            )
        })
        .join()
        .expect("the test thread");
        assert!((0.12..0.5).contains(&credited), "credited {credited} s");
        assert!(own < 0.05, "the caller itself used {own} s");
    }

    #[test]
    fn work_on_the_callers_own_thread_is_not_counted_twice() {
        // The caller is the pool's only thread, so both halves run on it.
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .expect("a pool");
        let (credited, own) = pool.install(|| {
            let own = ThreadTime::now();
            let before = handed_off_cpu_seconds();
            join(|| spin(40), || spin(40));
            (
                handed_off_cpu_seconds() - before,
                own.elapsed().as_secs_f64(),
            )
        });
        assert_eq!(credited, 0.0);
        assert!(own >= 0.08, "the caller used {own} s");
    }
}
