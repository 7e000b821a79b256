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
        // SAFETY: plain syscall with constant flags.
        let rc = unsafe { libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE) };
        if rc == 0 {
            applied.memory_locked = true;
            tracing::info!("memory locked (mlockall)");
        } else {
            tracing::warn!(error = %std::io::Error::last_os_error(), "mlockall refused; continuing unlocked (needs CAP_IPC_LOCK or LimitMEMLOCK=infinity)");
        }
    }
    if !cfg.cpu_affinity.is_empty() {
        // SAFETY: cpu_set_t is plain data; zeroed is the empty set.
        let mut set: libc::cpu_set_t = unsafe { core::mem::zeroed() };
        for &cpu in &cfg.cpu_affinity {
            // SAFETY: `cpu` < 1024 (validated) fits CPU_SETSIZE.
            unsafe { libc::CPU_SET(cpu, &mut set) };
        }
        // SAFETY: pid 0 = the calling thread; `set` is a valid cpu_set_t.
        let rc =
            unsafe { libc::sched_setaffinity(0, core::mem::size_of::<libc::cpu_set_t>(), &set) };
        if rc == 0 {
            applied.affinity_set = true;
            tracing::info!(cpus = ?cfg.cpu_affinity, "control thread pinned");
        } else {
            tracing::warn!(cpus = ?cfg.cpu_affinity, error = %std::io::Error::last_os_error(), "CPU affinity refused; continuing unpinned");
        }
    }
    if cfg.fifo_priority > 0 {
        let param = libc::sched_param {
            sched_priority: cfg.fifo_priority,
        };
        // SAFETY: valid thread handle of the caller and a valid sched_param.
        let rc =
            unsafe { libc::pthread_setschedparam(libc::pthread_self(), libc::SCHED_FIFO, &param) };
        if rc == 0 {
            applied.fifo_priority = Some(cfg.fifo_priority);
            tracing::info!(
                priority = cfg.fifo_priority,
                "control thread runs SCHED_FIFO"
            );
        } else {
            tracing::warn!(priority = cfg.fifo_priority, error = %std::io::Error::from_raw_os_error(rc), "SCHED_FIFO refused; continuing with the default scheduler (needs CAP_SYS_NICE or LimitRTPRIO)");
        }
    }
    applied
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
