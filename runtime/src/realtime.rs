//! Real-time set-up at start-up: lock memory, SCHED_FIFO, CPU pinning. Each
//! step reports its outcome; without the privilege the runtime warns and goes on.

use bk_firmware_config::RealtimeConfig;

/// What each requested step did.
#[derive(Clone, Debug, PartialEq, Eq, Default)]
pub struct RealtimeReport {
    /// `mlockall`, if requested.
    pub lock_memory: Option<Result<(), String>>,
    /// SCHED_FIFO at the configured priority, if requested.
    pub sched_fifo: Option<Result<(), String>>,
    /// CPU pinning, if requested.
    pub cpu: Option<Result<(), String>>,
}

impl RealtimeReport {
    /// One line per step, e.g. `sched_fifo 80: failed: Operation not permitted`.
    pub fn lines(&self, cfg: &RealtimeConfig) -> Vec<String> {
        let mut out = Vec::new();
        let line = |name: String, r: &Option<Result<(), String>>| match r {
            None => format!("{name}: not requested"),
            Some(Ok(())) => format!("{name}: ok"),
            Some(Err(e)) => format!("{name}: failed: {e} (continuing without it)"),
        };
        out.push(line("mlockall".into(), &self.lock_memory));
        out.push(line(
            format!("sched_fifo {}", cfg.sched_fifo_priority),
            &self.sched_fifo,
        ));
        out.push(line(format!("cpu {}", cfg.cpu_label()), &self.cpu));
        out
    }
}

fn last_os_error() -> String {
    std::io::Error::last_os_error().to_string()
}

/// Applies the configuration to the calling thread (and, for `mlockall`, the process).
pub fn apply(cfg: &RealtimeConfig) -> RealtimeReport {
    let mut r = RealtimeReport::default();
    if cfg.lock_memory {
        // SAFETY: plain libc call with constant flags.
        let rc = unsafe { libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE) };
        r.lock_memory = Some(if rc == 0 {
            Ok(())
        } else {
            Err(last_os_error())
        });
    }
    if cfg.sched_fifo_priority > 0 {
        let param = libc::sched_param {
            sched_priority: cfg.sched_fifo_priority as i32,
        };
        // SAFETY: `param` is valid; pid 0 is the calling thread.
        let rc = unsafe { libc::sched_setscheduler(0, libc::SCHED_FIFO, &param) };
        r.sched_fifo = Some(if rc == 0 {
            Ok(())
        } else {
            Err(last_os_error())
        });
    }
    if let Some(cpu) = cfg.cpu {
        // SAFETY: a zeroed cpu_set_t is a valid empty set; CPU_SET writes within it.
        let rc = unsafe {
            let mut set: libc::cpu_set_t = std::mem::zeroed();
            libc::CPU_SET(cpu as usize, &mut set);
            libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &set)
        };
        r.cpu = Some(if rc == 0 {
            Ok(())
        } else {
            Err(last_os_error())
        });
    }
    r
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nothing_requested_does_nothing() {
        let cfg = RealtimeConfig {
            lock_memory: false,
            sched_fifo_priority: 0,
            cpu: None,
        };
        let r = apply(&cfg);
        assert_eq!(r, RealtimeReport::default());
        assert!(r.lines(&cfg).iter().all(|l| l.ends_with("not requested")));
    }

    #[test]
    fn an_impossible_cpu_is_reported_not_fatal() {
        let cfg = RealtimeConfig {
            lock_memory: false,
            sched_fifo_priority: 0,
            cpu: Some(1000),
        };
        let r = apply(&cfg);
        assert!(matches!(r.cpu, Some(Err(_))), "{r:?}");
        assert!(r.lines(&cfg)[2].contains("continuing without it"));
    }
}
