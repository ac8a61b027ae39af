//! A full disk, a read-only folder and a missing permission (scripts/storage-check.sh): each
//! is a clear error with exit status 74 that names the path, leaves no partial file and the
//! finished cells byte-identical, and a sweep stopped half way resumes to the same results.
//! The script needs root for its tmpfs mounts (in a private mount namespace, gone when it
//! ends); elsewhere it says SKIP and this test reports the skip.

mod common;

#[test]
fn full_read_only_and_forbidden_folders_are_clear_errors_that_keep_the_finished_cells() {
    let Some(said) = common::check_script("storage-check.sh") else { return };
    assert_eq!(said.lines().filter(|l| l.starts_with("ok ")).count(), 7, "{said}");
}
