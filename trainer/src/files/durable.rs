//! Files a killed or starved trainer never leaves half-written.
//!
//! A run folder is what `--resume` continues from, so every file in it that a
//! resume reads (checkpoints, `state.json`, the logs it truncates, cached
//! responses) is replaced whole or not at all: written beside its place as
//! `NAME.part`, synced, then renamed over it. A SIGKILL at any moment leaves
//! either the old file or the new one; a full disk fails the write of the
//! `.part` file (which is removed) and leaves the good file where it was.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// Set (to anything) in a trainer's environment, this makes every
/// [`write_atomic`] a *stop point*: the process stops itself (`SIGSTOP`) once
/// the `.part` file is written and synced, before the rename, and again once
/// the rename is done, and goes on when it is sent `SIGCONT`.
///
/// It is how the kill/resume tests place a `SIGKILL` by the run's progress
/// rather than by the clock: a parent that waits for the stops (`waitpid`
/// with `WUNTRACED`) knows how far the run has got and can kill it inside a
/// write, at a write's end, or at a random moment between two of them, and the
/// number of kills does not depend on how fast the machine is. Unset (as
/// always outside those tests) it costs one cached look-up per write.
pub const STOP_AT_WRITES_ENV: &str = "BK_STOP_AT_WRITES";

/// Where a [`write_atomic`] stops when [`STOP_AT_WRITES_ENV`] is set.
fn stop_point() {
    static ON: OnceLock<bool> = OnceLock::new();
    if *ON.get_or_init(|| std::env::var_os(STOP_AT_WRITES_ENV).is_some()) {
        // Stops every thread of the process until SIGCONT; an error (which
        // raise(3) does not give for a valid signal) just skips the stop.
        let _ = signal_hook::low_level::raise(signal_hook::consts::SIGSTOP);
    }
}

/// The compressed twin of `path`: `NAME.gz` beside it.
pub fn gz_path(path: &Path) -> PathBuf {
    let mut name = path.file_name().unwrap_or_default().to_os_string();
    name.push(".gz");
    path.with_file_name(name)
}

/// The bytes of `path`; where only its gzip twin ([`gz_path`]) is there,
/// that one's, decompressed. Run folders kept as a record (the grids in
/// `docs/`) compress their bulky state and response tables so that a clone
/// stays small; everything that reads a run reads them through this. A
/// path named `*.gz` itself whose bytes are gzip's is decompressed too.
pub fn read_maybe_compressed(path: &Path) -> std::io::Result<Vec<u8>> {
    use std::io::Read;
    let gunzip = |bytes: &[u8]| -> std::io::Result<Vec<u8>> {
        let mut out = Vec::new();
        flate2::read::GzDecoder::new(bytes).read_to_end(&mut out)?;
        Ok(out)
    };
    match std::fs::read(path) {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound && gz_path(path).is_file() => {
            gunzip(&std::fs::read(gz_path(path))?)
        }
        Ok(bytes)
            if bytes.starts_with(&[0x1f, 0x8b]) && path.extension().is_some_and(|e| e == "gz") =>
        {
            gunzip(&bytes)
        }
        other => other,
    }
}

/// Whether `path`, or its gzip twin, is a file.
pub fn is_file_maybe_compressed(path: &Path) -> bool {
    path.is_file() || gz_path(path).is_file()
}

/// Where [`write_atomic`] writes before the rename.
pub fn part_path(path: &Path) -> PathBuf {
    let mut name = path.file_name().unwrap_or_default().to_os_string();
    name.push(".part");
    path.with_file_name(name)
}

/// Replaces `path` with `bytes` atomically: the file has its old contents or
/// the new ones, never a part of them, whatever happens during the call.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let part = part_path(path);
    let written = (|| {
        let mut f = std::fs::File::create(&part)?;
        f.write_all(bytes)?;
        f.sync_all()
    })();
    if let Err(e) = written {
        let _ = std::fs::remove_file(&part);
        return Err(e);
    }
    stop_point();
    std::fs::rename(&part, path)?;
    stop_point();
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_file_kept_compressed_reads_as_the_plain_one() {
        let dir = std::env::temp_dir().join(format!("bk-gz-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let plain = dir.join("state.json");
        assert_eq!(gz_path(&plain), dir.join("state.json.gz"));
        assert!(!is_file_maybe_compressed(&plain));
        assert_eq!(
            read_maybe_compressed(&plain).unwrap_err().kind(),
            std::io::ErrorKind::NotFound
        );
        let mut gz = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::best());
        gz.write_all(b"{\"rounds\": []}").unwrap();
        std::fs::write(gz_path(&plain), gz.finish().unwrap()).unwrap();
        assert!(is_file_maybe_compressed(&plain));
        assert_eq!(read_maybe_compressed(&plain).unwrap(), b"{\"rounds\": []}");
        // The plain file, where both are there, is the one read.
        std::fs::write(&plain, b"plain").unwrap();
        assert_eq!(read_maybe_compressed(&plain).unwrap(), b"plain");
        // The gzip file named itself reads decompressed too.
        assert_eq!(
            read_maybe_compressed(&gz_path(&plain)).unwrap(),
            b"{\"rounds\": []}"
        );
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn a_file_is_replaced_whole_and_a_failed_write_keeps_the_old_one() {
        let dir = std::env::temp_dir().join(format!("bk-durable-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("state.json");
        write_atomic(&p, b"old").unwrap();
        write_atomic(&p, b"new contents").unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"new contents");
        assert!(!part_path(&p).exists());
        assert_eq!(part_path(&p), dir.join("state.json.part"));
        // A write that cannot happen (the folder is gone) leaves nothing behind.
        let gone = dir.join("no/such/folder/checkpoint.bkppo");
        assert!(write_atomic(&gone, b"x").is_err());
        let _ = std::fs::remove_dir_all(&dir);
    }
}
