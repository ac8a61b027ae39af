//! A full disk, a read-only folder and a missing permission (scripts/storage-check.sh): each
//! is a clear error with exit status 74 that names the path, leaves no partial file and the
//! finished cells byte-identical, and a sweep stopped half way resumes to the same results.
//! The script needs root for its tmpfs mounts (in a private mount namespace, gone when it
//! ends); elsewhere it says SKIP and this test reports the skip.

use std::path::Path;
use std::process::Command;

#[test]
fn full_read_only_and_forbidden_folders_are_clear_errors_that_keep_the_finished_cells() {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scripts/storage-check.sh");
    let out = Command::new("bash").arg(script).arg(env!("CARGO_BIN_EXE_workbench")).output().expect("run the script");
    let said = String::from_utf8_lossy(&out.stdout).into_owned();
    if out.status.code() == Some(3) {
        eprintln!("{}", said.lines().find(|l| l.starts_with("SKIP:")).unwrap_or("SKIP"));
        return;
    }
    assert!(out.status.success(), "{said}\n{}", String::from_utf8_lossy(&out.stderr));
    assert_eq!(said.lines().filter(|l| l.starts_with("ok ")).count(), 7, "{said}");
}
