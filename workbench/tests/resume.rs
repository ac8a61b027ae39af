//! `train --resume` after kill -9 ends bitwise like an uninterrupted run, and a diverging run
//! stops naming the iteration and the term, keeping the last good checkpoint.

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn wb() -> Command {
    Command::new(env!("CARGO_BIN_EXE_workbench"))
}

const ARGS: &[&str] = &[
    "train",
    "--task",
    "reacher",
    "--steps",
    "30720",
    "--episodes",
    "3",
    "--set",
    "ppo.n_steps=512",
    "--set",
    "checkpoint_every=2",
];

/// Start `ARGS` into `out` and SIGKILL it shortly after its first checkpoint, before it ends.
fn kill_after_a_checkpoint(out: &Path) {
    let mut child = wb().args(ARGS).arg("--out").arg(out).stdout(Stdio::null()).stderr(Stdio::null()).spawn().unwrap();
    let start = Instant::now();
    while !out.join("checkpoint/state.json").exists() {
        assert!(start.elapsed() < Duration::from_secs(120), "no checkpoint appeared");
        std::thread::sleep(Duration::from_millis(5));
    }
    std::thread::sleep(Duration::from_millis(150));
    child.kill().unwrap(); // SIGKILL
    child.wait().unwrap();
    assert!(!out.join("eval.json").exists(), "the kill must land before the run ends");
}

#[test]
fn kill_minus_nine_then_resume_matches_the_uninterrupted_run() {
    let tmp = tempfile::tempdir().unwrap();
    let straight = tmp.path().join("straight");
    let o = wb().args(ARGS).arg("--out").arg(&straight).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));

    let killed = tmp.path().join("killed");
    kill_after_a_checkpoint(&killed);

    let o = wb().args(["train", "--resume"]).arg(&killed).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stderr).contains("resuming"), "it resumed rather than restarted");
    let bytes = |d: &Path, f: &str| std::fs::read(d.join(f)).unwrap();
    assert_eq!(bytes(&straight, "model.safetensors"), bytes(&killed, "model.safetensors"), "final weights differ");
    assert_eq!(bytes(&straight, "eval.json"), bytes(&killed, "eval.json"), "evaluation differs");
    let rows = |d: &Path| std::fs::read_to_string(d.join("metrics.csv")).unwrap().lines().count();
    assert_eq!(rows(&straight), rows(&killed), "metrics.csv has one row per iteration after the resume too");

    let o = wb().args(["train", "--resume"]).arg(&killed).output().unwrap();
    assert!(!o.status.success() && String::from_utf8_lossy(&o.stderr).contains("finished"));
}

#[test]
fn divergence_stops_naming_iteration_and_term_and_keeps_the_checkpoint() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("run");
    // A learning rate of 3 blows the policy up in iteration 5 (deterministic at this seed).
    let o = wb()
        .args([
            "train",
            "--steps",
            "8192",
            "--set",
            "ppo.learning_rate=3",
            "--set",
            "ppo.n_steps=512",
            "--set",
            "checkpoint_every=2",
            "--out",
        ])
        .arg(&out)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success(), "{err}");
    assert!(err.contains("iteration 5") && err.contains("policy_loss is NaN") && err.contains("checkpoint"), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    assert!(out.join("checkpoint/state.json").exists(), "the last good checkpoint is kept");
    assert!(!out.join("model.safetensors").exists(), "no final model from a diverged run");

    // The checkpoint resumes with options a checkpoint does not fix, and refuses the rest.
    let resume = |set: &str| wb().args(["train", "--resume"]).arg(&out).args(["--set", set]).output().unwrap();
    let o = resume("seed=4");
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("--set seed") && err.contains("only ppo.*"), "{err}");
    let o = resume("ppo.learning_rate=3e-4");
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(err.contains("resuming") && err.contains("iteration 4") && err.contains("ppo.learning_rate=3e-4"), "{err}");
    let config = std::fs::read_to_string(out.join("config.toml")).unwrap();
    assert!(config.contains("learning_rate = 0.0003"), "the config records the new rate: {config}");
    assert!(out.join("model.safetensors").exists() && out.join("eval.json").exists());
    let verify = wb().arg("verify").arg(&out).output().unwrap();
    assert!(verify.status.success(), "{}", String::from_utf8_lossy(&verify.stdout));
}

#[test]
fn a_damaged_checkpoint_is_refused_by_resume() {
    let tmp = tempfile::tempdir().unwrap();
    let killed = tmp.path().join("killed");
    kill_after_a_checkpoint(&killed);
    // The kill may land between a checkpoint's swap steps; damage whichever one resume would read.
    let dir =
        ["checkpoint", "checkpoint.old"].map(|c| killed.join(c)).into_iter().find(|c| c.join("state.json").exists());
    let policy = dir.expect("a checkpoint is kept").join("policy.safetensors");
    let mut bytes = std::fs::read(&policy).unwrap();
    let last = bytes.len() - 1;
    bytes[last] ^= 0x01;
    std::fs::write(&policy, bytes).unwrap();
    let o = wb().args(["train", "--resume"]).arg(&killed).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("the checkpoint is damaged") && !err.contains("panicked"), "{err}");
}
