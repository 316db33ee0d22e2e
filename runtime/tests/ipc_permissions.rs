//! Who may move the robot, locally: the files iceoryx2 makes for the
//! runtime's services (shared memory in `/dev/shm`, the service, node and
//! monitoring files and event sockets under `/tmp/iceoryx2/`) admit no other
//! user. iceoryx2 creates them owner-only unless its `dev_permissions`
//! feature is on; this test fails if anyone turns it on (or a later iceoryx2
//! widens its defaults). Processes of the same user are not kept out by file
//! modes: the runtime's second-publisher check (`fault::SECOND_SOURCE`) is
//! what guards against them.

use bk_runtime::ipc::{create_node, publisher, subscriber};
use bk_shared::ipc::LowState;
use std::os::unix::fs::{FileTypeExt, MetadataExt, PermissionsExt};
use std::path::{Path, PathBuf};

/// Every file under `dir` (recursively) with its metadata.
fn walk(dir: &Path, out: &mut Vec<(PathBuf, std::fs::Metadata)>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for e in entries.flatten() {
        let p = e.path();
        let Ok(m) = std::fs::symlink_metadata(&p) else {
            continue; // removed meanwhile by a process that ended
        };
        let is_dir = m.is_dir();
        out.push((p.clone(), m));
        if is_dir {
            walk(&p, out);
        }
    }
}

#[test]
fn the_services_files_admit_no_other_user() {
    // SAFETY: geteuid has no preconditions.
    let uid = unsafe { libc::geteuid() };
    let start = std::time::SystemTime::now() - std::time::Duration::from_secs(1);
    let name = format!("bk_perm_{}", std::process::id());
    let node = create_node(&name).unwrap();
    let service = format!("{name}/low_state");
    let pub_ = publisher::<LowState>(&node, &service).unwrap();
    let sub = subscriber::<LowState>(&node, &service).unwrap();
    pub_.send_copy(LowState::new()).unwrap();
    assert!(sub.receive().unwrap().is_some(), "the service works");

    let mut files = Vec::new();
    walk(Path::new("/tmp/iceoryx2"), &mut files);
    let shm: Vec<_> = std::fs::read_dir("/dev/shm")
        .unwrap()
        .flatten()
        .filter(|e| {
            e.file_name()
                .to_string_lossy()
                .starts_with(bk_runtime::ipc::FILE_PREFIX)
        })
        .filter_map(|e| Some((e.path(), std::fs::symlink_metadata(e.path()).ok()?)))
        .collect();
    let fresh = |m: &std::fs::Metadata| m.modified().is_ok_and(|t| t >= start);
    // This test's own service made some of each kind.
    assert!(
        shm.iter().any(|(_, m)| fresh(m)),
        "no iceoryx2 shared memory made now in /dev/shm"
    );
    assert!(
        files.iter().any(|(_, m)| fresh(m) && !m.is_dir()),
        "no iceoryx2 file made now under /tmp/iceoryx2"
    );
    let mut checked = 0;
    for (p, m) in files.iter().chain(shm.iter()) {
        if m.uid() != uid {
            continue;
        }
        let mode = m.permissions().mode() & 0o777;
        if m.is_dir() {
            // Others may look in, never create or remove.
            assert_eq!(mode & 0o022, 0, "{}: mode {mode:o}", p.display());
        } else {
            assert!(
                m.is_file() || m.file_type().is_socket(),
                "{}: unexpected kind",
                p.display()
            );
            assert_eq!(
                mode & 0o077,
                0,
                "{}: mode {mode:o}: readable or writable by others",
                p.display()
            );
        }
        checked += 1;
    }
    println!(
        "{checked} iceoryx2 files and folders checked ({} in /dev/shm)",
        shm.len()
    );
    drop((sub, pub_, node));
}
