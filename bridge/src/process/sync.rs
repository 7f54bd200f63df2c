//! Locking shared state between the runtime's threads.

use std::sync::{Mutex, MutexGuard};

/// Locks `m`, also when a thread panicked while holding it: the values shared here (latest
/// frames, poses, counters, commands) are plain data that a panic cannot leave half-written,
/// and a robot must keep stopping rather than cascade the panic.
pub fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|e| e.into_inner())
}
