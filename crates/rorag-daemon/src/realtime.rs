//! Optional real-time set-up of the calling (control) thread, from
//! `[realtime]`. Every step the system refuses (no `CAP_IPC_LOCK`, no
//! `CAP_SYS_NICE`/`LimitRTPRIO`, a CPU that does not exist) is logged as a
//! warning and the daemon continues without it.

use crate::daemon_config::RealtimeConfig;

/// What was applied.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Applied {
    /// `mlockall` succeeded.
    pub memory_locked: bool,
    /// `SCHED_FIFO` at this priority is in force.
    pub fifo_priority: Option<i32>,
    /// The affinity mask was set.
    pub affinity_set: bool,
}

/// Applies `cfg` to the calling thread (call it from the control thread,
/// after spawning the threads that must not inherit it).
pub fn apply(cfg: &RealtimeConfig) -> Applied {
    let mut applied = Applied::default();
    if cfg.lock_memory {
        match lock_memory() {
            Ok(()) => {
                applied.memory_locked = true;
                tracing::info!("memory locked (mlockall)");
            }
            Err(error) => {
                tracing::warn!(%error, "mlockall refused; continuing unlocked (needs CAP_IPC_LOCK or LimitMEMLOCK=infinity)")
            }
        }
    }
    if !cfg.cpu_affinity.is_empty() {
        match pin_current_thread(&cfg.cpu_affinity) {
            Ok(()) => {
                applied.affinity_set = true;
                tracing::info!(cpus = ?cfg.cpu_affinity, "control thread pinned");
            }
            Err(error) => {
                tracing::warn!(cpus = ?cfg.cpu_affinity, %error, "CPU affinity refused; continuing unpinned")
            }
        }
    }
    if cfg.fifo_priority > 0 {
        match set_fifo_priority(cfg.fifo_priority) {
            Ok(()) => {
                applied.fifo_priority = Some(cfg.fifo_priority);
                tracing::info!(
                    priority = cfg.fifo_priority,
                    "control thread runs SCHED_FIFO"
                );
            }
            Err(error) => {
                tracing::warn!(priority = cfg.fifo_priority, %error, "SCHED_FIFO refused; continuing with the default scheduler (needs CAP_SYS_NICE or LimitRTPRIO)")
            }
        }
    }
    applied
}

/// `mlockall(MCL_CURRENT | MCL_FUTURE)`: no page of this process is paged out.
pub fn lock_memory() -> std::io::Result<()> {
    // SAFETY: plain syscall with constant flags.
    if unsafe { libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE) } == 0 {
        Ok(())
    } else {
        Err(std::io::Error::last_os_error())
    }
}

/// Sets the calling thread's timer slack (`PR_SET_TIMERSLACK`) to `ns`
/// (at least 1: 0 would mean "back to the default", 50 us). The kernel may
/// fire a timer of a normal thread up to its slack late to batch wake-ups;
/// under `SCHED_FIFO` it uses none anyway.
pub fn set_timer_slack_ns(ns: u64) -> std::io::Result<()> {
    // SAFETY: plain prctl with an integer argument.
    if unsafe { libc::prctl(libc::PR_SET_TIMERSLACK, ns.max(1) as libc::c_ulong, 0, 0, 0) } == 0 {
        Ok(())
    } else {
        Err(std::io::Error::last_os_error())
    }
}

/// The calling thread's timer slack, ns.
pub fn timer_slack_ns() -> u64 {
    // SAFETY: plain prctl; returns the slack.
    let slack = unsafe { libc::prctl(libc::PR_GET_TIMERSLACK, 0, 0, 0, 0) };
    slack.max(0) as u64
}

/// Restricts the calling thread to `cpus`.
pub fn pin_current_thread(cpus: &[usize]) -> std::io::Result<()> {
    // SAFETY: cpu_set_t is plain data; zeroed is the empty set.
    let mut set: libc::cpu_set_t = unsafe { core::mem::zeroed() };
    for &cpu in cpus {
        if cpu >= libc::CPU_SETSIZE as usize {
            return Err(std::io::Error::from(std::io::ErrorKind::InvalidInput));
        }
        // SAFETY: `cpu` < CPU_SETSIZE.
        unsafe { libc::CPU_SET(cpu, &mut set) };
    }
    // SAFETY: pid 0 = the calling thread; `set` is a valid cpu_set_t.
    let rc = unsafe { libc::sched_setaffinity(0, core::mem::size_of::<libc::cpu_set_t>(), &set) };
    if rc == 0 {
        Ok(())
    } else {
        Err(std::io::Error::last_os_error())
    }
}

/// The CPUs the calling thread may run on (empty if the kernel will not say).
pub fn allowed_cpus() -> Vec<usize> {
    // SAFETY: cpu_set_t is plain data; zeroed is the empty set.
    let mut set: libc::cpu_set_t = unsafe { core::mem::zeroed() };
    // SAFETY: pid 0 = the calling thread; `set` is a valid, writable cpu_set_t.
    let rc =
        unsafe { libc::sched_getaffinity(0, core::mem::size_of::<libc::cpu_set_t>(), &mut set) };
    if rc != 0 {
        return Vec::new();
    }
    (0..libc::CPU_SETSIZE as usize)
        // SAFETY: `cpu` < CPU_SETSIZE.
        .filter(|&cpu| unsafe { libc::CPU_ISSET(cpu, &set) })
        .collect()
}

/// `SCHED_FIFO` at `priority` (1..=99) for the calling thread.
pub fn set_fifo_priority(priority: i32) -> std::io::Result<()> {
    let param = libc::sched_param {
        sched_priority: priority,
    };
    // SAFETY: valid thread handle of the caller and a valid sched_param.
    let rc = unsafe { libc::pthread_setschedparam(libc::pthread_self(), libc::SCHED_FIFO, &param) };
    if rc == 0 {
        Ok(())
    } else {
        Err(std::io::Error::from_raw_os_error(rc))
    }
}

/// Whether this process may use `SCHED_FIFO` (probed on a short-lived
/// thread, so the caller's scheduling is untouched).
pub fn fifo_permitted() -> bool {
    std::thread::spawn(|| {
        let param = libc::sched_param { sched_priority: 1 };
        // SAFETY: the probe thread's own handle and a valid sched_param.
        unsafe { libc::pthread_setschedparam(libc::pthread_self(), libc::SCHED_FIFO, &param) == 0 }
    })
    .join()
    .unwrap_or(false)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nothing_requested_nothing_applied() {
        assert_eq!(apply(&RealtimeConfig::default()), Applied::default());
    }

    #[test]
    fn timer_slack_is_set_to_the_nanosecond() {
        std::thread::spawn(|| {
            set_timer_slack_ns(1).unwrap();
            assert_eq!(timer_slack_ns(), 1);
            set_timer_slack_ns(0).unwrap();
            assert_eq!(
                timer_slack_ns(),
                1,
                "0 is not passed on (it means the default)"
            );
        })
        .join()
        .unwrap();
    }

    #[test]
    fn impossible_cpu_warns_and_continues() {
        let cfg = RealtimeConfig {
            cpu_affinity: vec![1000],
            ..Default::default()
        };
        // Either refused (no such CPU) or, on a huge machine, applied: never a panic.
        let a = apply(&cfg);
        if a.affinity_set {
            // restore: allow all CPUs again
            let all = RealtimeConfig {
                cpu_affinity: (0..1024).collect(),
                ..Default::default()
            };
            apply(&all);
        }
    }
}
