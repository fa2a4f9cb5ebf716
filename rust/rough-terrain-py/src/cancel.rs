//! Long core calls that Ctrl-C can stop: the work runs on its own thread with the GIL
//! released while this thread polls Python's signal handlers.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use pyo3::prelude::*;

/// How often the signal handlers run while the work goes on.
const POLL: Duration = Duration::from_millis(50);

/// Runs `work(cancel)` on a worker thread with the GIL released, running Python's signal
/// handlers every [`POLL`]. When one raises (KeyboardInterrupt on Ctrl-C), the flag is set,
/// the worker is waited for (it stops between cases), and that exception is returned.
pub fn cancellable<T: Send>(
    py: Python<'_>,
    work: impl FnOnce(&AtomicBool) -> T + Send,
) -> PyResult<T> {
    let cancel = AtomicBool::new(false);
    let done = AtomicBool::new(false);
    let waiter = std::thread::current();
    std::thread::scope(|scope| {
        let (flag, finished) = (&cancel, &done);
        let worker = scope.spawn(move || {
            // Set `done` and wake the waiter even if the work panics.
            struct Wake<'a>(&'a AtomicBool, std::thread::Thread);
            impl Drop for Wake<'_> {
                fn drop(&mut self) {
                    self.0.store(true, Ordering::Release);
                    self.1.unpark();
                }
            }
            let _wake = Wake(finished, waiter);
            work(flag)
        });
        while !done.load(Ordering::Acquire) {
            py.detach(|| std::thread::park_timeout(POLL));
            if done.load(Ordering::Acquire) {
                break;
            }
            if let Err(e) = py.check_signals() {
                cancel.store(true, Ordering::Relaxed);
                let _ = py.detach(|| worker.join());
                return Err(e);
            }
        }
        Ok(py
            .detach(|| worker.join())
            .unwrap_or_else(|panic| std::panic::resume_unwind(panic)))
    })
}
