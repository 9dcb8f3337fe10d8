//! Temporary files never outlive a killed command, and a killed write leaves all of a run's
//! files or none.
//!
//! [`install`] starts a thread that waits for SIGTERM, SIGINT and SIGHUP (signal-hook's
//! iterator: the handler itself only wakes the thread, so nothing unsafe runs in signal
//! context). On a signal the thread takes the [`PENDING`] lock, removes every temporary
//! registered there, and ends the process as the signal's default action would (the exit
//! status a shell sees is unchanged). A writer registers each temporary before it writes it
//! ([`register`]) and holds the lock while it renames its temporaries into place
//! ([`Renaming`]), so a signal that arrives during the renames waits for the last one: the
//! output set is then complete, never half replaced. A signal during the computation, before
//! any temporary exists, removes nothing (no file of the run was written).

use std::path::PathBuf;
use std::sync::{Mutex, MutexGuard, PoisonError};

use signal_hook::consts::{SIGHUP, SIGINT, SIGTERM};

/// The temporaries that exist now, written by this process and not renamed yet.
static PENDING: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

fn pending() -> MutexGuard<'static, Vec<PathBuf>> {
    // A writer that panicked while holding the lock left a valid list.
    PENDING.lock().unwrap_or_else(PoisonError::into_inner)
}

/// Starts the signal thread (once, at the start of the command). If the handlers cannot be
/// installed the command runs without them: the next run into the same directory still
/// removes what a killed run left (`OutputSet::open`).
pub fn install() {
    let Ok(mut signals) = signal_hook::iterator::Signals::new([SIGTERM, SIGINT, SIGHUP]) else {
        return;
    };
    let _ = std::thread::Builder::new().name("ergc-signals".into()).spawn(move || {
        if let Some(signal) = signals.forever().next() {
            let mut temps = pending();
            for t in temps.drain(..) {
                let _ = std::fs::remove_file(t);
            }
            // Still holding the lock: no writer renames after this point.
            let _ = signal_hook::low_level::emulate_default_handler(signal);
            std::process::exit(128 + signal);
        }
    });
}

/// Records `path` as a temporary to remove if the process is killed; call before creating it.
pub fn register(path: PathBuf) {
    pending().push(path);
}

/// Forgets `path` (it was renamed into place or removed by its writer).
pub fn forget(path: &std::path::Path) {
    pending().retain(|p| p != path);
}

/// Held while a set of temporaries is renamed into place: a signal waits until it is dropped.
pub struct Renaming(MutexGuard<'static, Vec<PathBuf>>);

impl Renaming {
    /// Takes the lock (a signal being handled finishes first: its temporaries are gone).
    pub fn start() -> Self {
        Renaming(pending())
    }

    /// Forgets `path` under the held lock (it was renamed or removed).
    pub fn done(&mut self, path: &std::path::Path) {
        self.0.retain(|p| p != path);
    }
}

/// Test hook: with `ERGC_TEST_SIGNAL_AT=<point>` the process sends itself SIGTERM at that
/// point of a write (`temporaries`: all temporaries written, none renamed; `renaming`: during
/// the renames) and then waits, so that the tests can check what a signal at that moment
/// leaves behind. Without the variable this does nothing.
pub fn test_signal_at(point: &str) {
    if std::env::var_os("ERGC_TEST_SIGNAL_AT").is_some_and(|v| v == point) {
        let _ = signal_hook::low_level::raise(SIGTERM);
        // The signal thread ends the process; give it time, then go on as if nothing came.
        if point != "renaming" {
            std::thread::sleep(std::time::Duration::from_secs(10));
        }
    }
}
