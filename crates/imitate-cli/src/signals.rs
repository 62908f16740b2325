//! Ctrl-C (SIGINT), SIGTERM and SIGHUP during a training command: the first asks the training
//! loop to stop after its current iteration ([`imitate::interrupt`]), which saves its checkpoint
//! and ends the command with [`INTERRUPTED_EXIT`]; a second ends the process at once, losing the
//! iterations since the last checkpoint. A scheduler's preemption (SIGTERM) or a closed terminal
//! (SIGHUP) thus costs no training.
//!
//! The commands that train take it: `expert`, `train`, `reproduce` with its local executor
//! (the request stands, so every run it has going stops, and it starts no other; the same
//! command continues them all) and the one-run commands each Ray task runs.

use std::sync::atomic::{AtomicBool, Ordering};

/// The exit status of a command stopped by a signal after saving its checkpoint (128 + SIGINT's
/// number, as a shell reports a process ended by Ctrl-C).
pub const INTERRUPTED_EXIT: i32 = 130;

static SIGNALLED: AtomicBool = AtomicBool::new(false);

/// Routes the signals to [`imitate::interrupt::request`] for the rest of the process.
pub fn stop_training_on_signals() -> anyhow::Result<()> {
    ctrlc::set_handler(|| {
        if SIGNALLED.swap(true, Ordering::SeqCst) {
            eprintln!("\nsecond signal: stopping now, without a checkpoint");
            std::process::exit(INTERRUPTED_EXIT);
        }
        eprintln!(
            "\nstopping after the current iteration, with its checkpoint (again to stop at once)"
        );
        imitate::interrupt::request();
    })
    .map_err(|e| anyhow::anyhow!("cannot take Ctrl-C and SIGTERM: {e}"))
}

/// Whether `e` is training stopped on request ([`imitate::Error::Interrupted`]).
pub fn is_interrupted(e: &anyhow::Error) -> bool {
    e.chain().any(|c| {
        matches!(
            c.downcast_ref::<imitate::Error>(),
            Some(imitate::Error::Interrupted { .. })
        )
    })
}
