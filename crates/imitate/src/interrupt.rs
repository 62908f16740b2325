//! A request to stop training at the next iteration boundary, made from outside the training
//! loop (the CLI turns Ctrl-C, SIGTERM and SIGHUP into one, the Python package Ctrl-C). Each
//! loop that sees it saves its checkpoint first and then returns [`crate::Error::Interrupted`],
//! so the run resumes exactly where it stopped. The request stands until [`clear`]ed: every run
//! a reproduction has going stops on one request, not only the first to see it.

use std::sync::atomic::{AtomicBool, Ordering};

static REQUESTED: AtomicBool = AtomicBool::new(false);

/// Asks the running training loop to stop after its current iteration.
pub fn request() {
    REQUESTED.store(true, Ordering::SeqCst);
}

/// Whether a stop was requested (and not cleared since).
pub fn requested() -> bool {
    REQUESTED.load(Ordering::SeqCst)
}

/// Drops the request, so the next run starts clean (the Python package clears it around each
/// call; a CLI command ends with its process).
pub fn clear() {
    REQUESTED.store(false, Ordering::SeqCst);
}
