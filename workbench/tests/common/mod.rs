//! What the tests that drive a `scripts/*-check.sh` share.

use std::path::Path;
use std::process::Command;

/// Run `scripts/<name>` on this build's workbench and return its stdout once it has passed, or
/// `None` when it said `SKIP: ...` (exit status 3), which is reported.
pub fn check_script(name: &str) -> Option<String> {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scripts").join(name);
    let out = Command::new("bash").arg(script).arg(env!("CARGO_BIN_EXE_workbench")).output().expect("run the script");
    let said = String::from_utf8_lossy(&out.stdout).into_owned();
    if out.status.code() == Some(3) {
        eprintln!("{}", said.lines().find(|l| l.starts_with("SKIP:")).unwrap_or("SKIP"));
        return None;
    }
    assert!(out.status.success(), "{name} failed:\n{said}\n{}", String::from_utf8_lossy(&out.stderr));
    Some(said)
}
