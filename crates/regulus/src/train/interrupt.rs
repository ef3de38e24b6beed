//! A request to stop training cleanly: every training loop in the process finishes the step
//! it is in, writes its checkpoint and logs, and returns with `interrupted` set, so that
//! `resume` continues exactly where it stopped.
//!
//! The request is process-wide, as the signals that usually make it are (Ctrl-C, SIGTERM): a
//! front end's signal handler calls [`request_stop`], and a study running several jobs stops
//! them all.

use std::sync::atomic::{AtomicBool, Ordering};

static STOP: AtomicBool = AtomicBool::new(false);

/// Asks every training loop in the process to stop after its current step. Safe to call
/// from a signal handler's thread.
pub fn request_stop() {
    STOP.store(true, Ordering::SeqCst);
}

/// Whether a stop has been requested (and not cleared since).
pub fn stop_requested() -> bool {
    STOP.load(Ordering::Relaxed)
}
