//! Real-time scheduling of the frame path (`[runtime] realtime_priority`).
//!
//! On a robot computer the model's inference keeps a core busy and the camera driver, the
//! DDS stack and the logger compete for the others; under normal (CFS) scheduling a depth
//! frame that arrives while they run waits its turn, which is what a depth -> command tail
//! is made of. With `realtime_priority = N` (1-89) the threads a frame and a stop go through
//! run under `SCHED_FIFO` at priority N and preempt everything at normal priority:
//!
//! - the geometric loop (perception, refinement, selection, the command),
//! - the LCM bus thread (LCM depth, state and operator messages, e-stop over LCM),
//! - the ROS 2 depth reader (a `sensor_msgs/Image` and its camera info decoded),
//! - the serial e-stop reader and the Go2 link's writer.
//!
//! The semantic loop (the model) stays at normal priority with its own niceness
//! (`semantic.nice`), so it only takes what the frame path leaves. The DDS library's own
//! receive threads are not ours and stay at normal priority.
//!
//! Every such thread waits on a socket, a queue or a timer between frames and does bounded
//! work per frame, so it never holds a core; the kernel's real-time throttling
//! (`/proc/sys/kernel/sched_rt_runtime_us`, 95 % by default) still leaves the rest of the
//! system a share if one ever spun.
//!
//! `SCHED_FIFO` needs `CAP_SYS_NICE` or an `RLIMIT_RTPRIO` of at least N: the systemd unit
//! (`bridge/systemd/semgeonav-bridge.service`) sets `LimitRTPRIO`. Without it the bridge
//! says so once and runs at normal priority (the robot is no less safe, its latency tail
//! is longer). 0, the default, leaves every thread at normal priority.

use std::sync::atomic::{AtomicBool, Ordering};

/// Highest priority accepted: 90-99 stay for the kernel's own real-time threads (migration,
/// watchdogs), and threaded interrupt handlers run at 50 under PREEMPT_RT, so the
/// recommended 40 lets the network card's handler deliver the frames the bridge waits for.
pub const MAX_PRIORITY: u8 = 89;

/// The one warning when the scheduling class cannot be changed.
static WARNED: AtomicBool = AtomicBool::new(false);

/// Puts the calling thread under `SCHED_FIFO` at `priority` (0: leaves it as it is). True
/// when the thread now runs at that priority; on failure the bridge warns once (naming the
/// fix) and the thread keeps its normal priority.
pub fn promote(what: &str, priority: u8) -> bool {
    if priority == 0 {
        return false;
    }
    match set_fifo(priority.min(MAX_PRIORITY)) {
        Ok(()) => {
            tracing::debug!(thread = what, priority, "real-time priority");
            true
        }
        Err(e) => {
            if !WARNED.swap(true, Ordering::Relaxed) {
                tracing::warn!(
                    "runtime.realtime_priority = {priority}: the {what} thread cannot run \
                     under SCHED_FIFO ({e}); the frame path runs at normal priority. Give the \
                     service LimitRTPRIO={priority} (bridge/systemd/semgeonav-bridge.service) \
                     or CAP_SYS_NICE"
                );
            } else {
                tracing::debug!(thread = what, "no real-time priority: {e}");
            }
            false
        }
    }
}

#[cfg(target_os = "linux")]
#[allow(unsafe_code)]
fn set_fifo(priority: u8) -> std::io::Result<()> {
    let param = libc::sched_param {
        sched_priority: libc::c_int::from(priority),
    };
    // Pid 0 is the calling thread. SCHED_RESET_ON_FORK: a thread this one starts (a DDS
    // library's, say) begins at normal priority instead of inheriting this one's.
    // SAFETY: `param` is a valid `sched_param` that the call only reads.
    let rc = unsafe {
        libc::sched_setscheduler(0, libc::SCHED_FIFO | libc::SCHED_RESET_ON_FORK, &param)
    };
    if rc == 0 {
        Ok(())
    } else {
        Err(std::io::Error::last_os_error())
    }
}

#[cfg(not(target_os = "linux"))]
fn set_fifo(_priority: u8) -> std::io::Result<()> {
    Err(std::io::Error::new(
        std::io::ErrorKind::Unsupported,
        "real-time scheduling is implemented for Linux only",
    ))
}

#[cfg(all(test, target_os = "linux"))]
mod tests {
    use super::*;

    /// (policy, priority) of the calling thread, from the kernel (glibc's
    /// pthread_getschedparam may answer from its own cache).
    #[allow(unsafe_code)]
    fn current() -> (libc::c_int, libc::c_int) {
        let mut param = libc::sched_param { sched_priority: 0 };
        // SAFETY: pid 0 is this thread; `param` is a live local the call writes.
        let policy = unsafe { libc::sched_getscheduler(0) };
        // SAFETY: as above.
        let rc = unsafe { libc::sched_getparam(0, &mut param) };
        assert!(policy >= 0 && rc == 0);
        (policy & !libc::SCHED_RESET_ON_FORK, param.sched_priority)
    }

    /// Whether this process may use SCHED_FIFO at `priority`: root, or RLIMIT_RTPRIO.
    #[allow(unsafe_code)]
    fn allowed(priority: u8) -> bool {
        let mut lim = libc::rlimit {
            rlim_cur: 0,
            rlim_max: 0,
        };
        // SAFETY: `lim` is a live local the call writes.
        let rc = unsafe { libc::getrlimit(libc::RLIMIT_RTPRIO, &mut lim) };
        // SAFETY: geteuid has no preconditions.
        let root = unsafe { libc::geteuid() } == 0;
        root || (rc == 0 && lim.rlim_cur >= u64::from(priority))
    }

    #[test]
    fn zero_leaves_the_thread_alone() {
        std::thread::spawn(|| {
            let before = current();
            assert!(!promote("test", 0));
            assert_eq!(current(), before);
        })
        .join()
        .unwrap();
    }

    /// Where the process may (root here, or LimitRTPRIO), the thread runs SCHED_FIFO at the
    /// priority asked, capped at MAX_PRIORITY; where it may not, it says so and stays
    /// SCHED_OTHER. A thread it starts afterwards and the other threads run SCHED_OTHER.
    #[test]
    fn promotes_only_the_calling_thread_or_reports_it_could_not() {
        std::thread::spawn(|| {
            let may = allowed(12);
            assert_eq!(promote("test", 12), may);
            if may {
                assert_eq!(current(), (libc::SCHED_FIFO, 12));
                assert!(promote("test", 99));
                assert_eq!(current(), (libc::SCHED_FIFO, i32::from(MAX_PRIORITY)));
                let child = std::thread::spawn(current).join().unwrap();
                assert_eq!(child, (libc::SCHED_OTHER, 0));
            } else {
                assert_eq!(current().0, libc::SCHED_OTHER);
            }
        })
        .join()
        .unwrap();
        assert_eq!(current().0, libc::SCHED_OTHER);
    }
}
