//! # bk-cli
//!
//! What every Banana Kick binary does alike at its edge. A user's error (a
//! missing file, a bad flag, a cut recording) ends the program with one clear
//! message and its causes and a non-zero exit status; a backtrace is for bugs.
//! Binaries return `anyhow::Result<()>` from `main`, and anyhow captures a
//! backtrace for every error when `RUST_BACKTRACE` is set, unless
//! `RUST_LIB_BACKTRACE` says otherwise: [`quiet_user_errors`] makes that the
//! default, so `RUST_BACKTRACE=1` still shows a panic's backtrace (a bug) and
//! `RUST_LIB_BACKTRACE=1` brings errors' backtraces back for debugging.
#![deny(missing_docs)]

/// The environment variable anyhow reads before `RUST_BACKTRACE`.
pub const LIB_BACKTRACE: &str = "RUST_LIB_BACKTRACE";

/// Errors returned from `main` print without a backtrace unless
/// `RUST_LIB_BACKTRACE` is set. Call it first thing in `main`, before any
/// other thread exists.
pub fn quiet_user_errors() {
    if std::env::var_os(LIB_BACKTRACE).is_none() {
        // SAFETY: called first in `main`, while the process has one thread, so
        // no other thread reads or writes the environment meanwhile.
        unsafe { std::env::set_var(LIB_BACKTRACE, "0") };
    }
}

/// A flag that SIGINT and SIGTERM set, for a binary's loops to poll and stop
/// cleanly (checkpoint, damp, close files). Register it before anything a
/// signal must be able to stop: a process started in the background by a
/// shell inherits SIGINT ignored, and only a registered handler undoes that.
pub fn stop_on_signals() -> std::io::Result<std::sync::Arc<std::sync::atomic::AtomicBool>> {
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register(sig, stop.clone())?;
    }
    Ok(stop)
}

/// Log lines (`tracing`) to standard error, filtered by `filter` (`EnvFilter`
/// syntax: `info`, `bk_runtime=debug`, …); a filter that does not parse is an
/// error for the user, not a silent default.
pub fn log_to_stderr(filter: &str) -> Result<(), tracing_subscriber::filter::ParseError> {
    let filter = tracing_subscriber::EnvFilter::try_new(filter)?;
    tracing_subscriber::fmt()
        .with_writer(std::io::stderr)
        .with_env_filter(filter)
        .init();
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_explicit_choice_is_kept() {
        // (The one test that changes this process's environment.)
        // SAFETY: no other test of this crate reads or writes the environment.
        unsafe { std::env::set_var(LIB_BACKTRACE, "1") };
        quiet_user_errors();
        assert_eq!(std::env::var(LIB_BACKTRACE).as_deref(), Ok("1"));
        unsafe { std::env::remove_var(LIB_BACKTRACE) };
        quiet_user_errors();
        assert_eq!(std::env::var(LIB_BACKTRACE).as_deref(), Ok("0"));
    }

    #[test]
    fn a_signal_sets_the_stop_flag() {
        let stop = stop_on_signals().unwrap();
        assert!(!stop.load(std::sync::atomic::Ordering::SeqCst));
        signal_hook::low_level::raise(signal_hook::consts::SIGTERM).unwrap();
        assert!(stop.load(std::sync::atomic::Ordering::SeqCst));
    }

    #[test]
    fn a_bad_log_filter_is_refused() {
        assert!(log_to_stderr("info,=[").is_err());
    }
}
