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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_explicit_choice_is_kept() {
        // (One test only: it changes this process's environment.)
        // SAFETY: the only test of this crate, so no other thread touches the environment.
        unsafe { std::env::set_var(LIB_BACKTRACE, "1") };
        quiet_user_errors();
        assert_eq!(std::env::var(LIB_BACKTRACE).as_deref(), Ok("1"));
        unsafe { std::env::remove_var(LIB_BACKTRACE) };
        quiet_user_errors();
        assert_eq!(std::env::var(LIB_BACKTRACE).as_deref(), Ok("0"));
    }
}
