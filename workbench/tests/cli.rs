//! The `workbench` binary end to end: happy paths and every bad input the issue lists
//! (each must exit non-zero, name the problem, not panic, and leave no partial output).

use std::path::Path;
use std::process::{Command, Output};

fn wb(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_workbench")).args(args).output().expect("run workbench")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// Non-zero exit, the message contains `needle`, and nothing panicked.
fn assert_fails_with(o: &Output, needle: &str) {
    let err = stderr(o);
    assert!(!o.status.success(), "expected failure, got success; stderr: {err}");
    assert!(err.contains(needle), "stderr should mention {needle:?}: {err}");
    assert!(!err.contains("panicked"), "must not panic: {err}");
}

fn write(dir: &Path, name: &str, text: &str) -> String {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p.display().to_string()
}

#[test]
fn bad_task_method_and_config_are_rejected_before_any_output() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("run");
    let out_s = out.display().to_string();
    assert_fails_with(&wb(&["train", "--task", "pendulumm", "--out", &out_s]), "unknown task 'pendulumm'");
    assert_fails_with(&wb(&["train", "--method", "vanila", "--out", &out_s]), "unknown method 'vanila'");
    let typo = write(tmp.path(), "typo.toml", "seed = 1\n[ppo]\nn_step = 128\n");
    assert_fails_with(&wb(&["train", "--config", &typo, "--out", &out_s]), "n_step");
    let malformed = write(tmp.path(), "bad.toml", "seed = = 1\n");
    assert_fails_with(&wb(&["train", "--config", &malformed, "--out", &out_s]), "bad.toml");
    let wrong_type = write(tmp.path(), "type.toml", "total_timesteps = \"many\"\n");
    assert_fails_with(&wb(&["train", "--config", &wrong_type, "--out", &out_s]), "total_timesteps");
    assert_fails_with(&wb(&["train", "--set", "ppo.batch_size=0", "--out", &out_s]), "ppo.batch_size");
    assert!(!out.exists(), "a rejected run must not create its output directory");
}

#[test]
fn rollout_rejects_bad_action_files_without_writing() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("rollout.csv");
    let out_s = out.display().to_string();
    let wrong_cols = write(tmp.path(), "a.csv", "a0\n0.1\n0.2\n");
    assert_fails_with(
        &wb(&["rollout", "--task", "reacher", "--actions", &wrong_cols, "--out", &out_s]),
        "1 columns but 2",
    );
    let ragged = write(tmp.path(), "b.csv", "a0,a1\n0.1,0.2\n0.3\n");
    assert_fails_with(&wb(&["rollout", "--task", "reacher", "--actions", &ragged, "--out", &out_s]), "line 3");
    let text = write(tmp.path(), "c.csv", "a0,a1\n0.1,0.2\n0.3,abc\n");
    assert_fails_with(
        &wb(&["rollout", "--task", "reacher", "--actions", &text, "--out", &out_s]),
        "'abc' is not a finite number",
    );
    assert_fails_with(&wb(&["rollout", "--task", "nope", "--actions", &text, "--out", &out_s]), "unknown task 'nope'");
    assert!(!out.exists());
}

#[test]
fn rollout_replays_from_reset_and_stops_at_the_episode_end() {
    let tmp = tempfile::tempdir().unwrap();
    let rows: Vec<String> = (0..205).map(|t| format!("{}", (t as f64 * 0.1).sin())).collect();
    let actions = write(tmp.path(), "u.csv", &format!("u\n{}\n", rows.join("\n")));
    let out = tmp.path().join("r.csv");
    let o = wb(&[
        "rollout",
        "--task",
        "pendulum",
        "--seed",
        "3",
        "--actions",
        &actions,
        "--out",
        &out.display().to_string(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = std::fs::read_to_string(&out).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines[0], "step,obs_0,obs_1,obs_2,reward,terminated,truncated");
    assert!(lines[1].starts_with("0,") && lines[1].ends_with(",0,0,0"), "{}", lines[1]);
    // 200-step time limit: header, reset row, then 200 steps, the last one truncated.
    assert_eq!(lines.len(), 1 + 1 + 200);
    assert!(lines[201].ends_with(",0,1"), "{}", lines[201]);
    // The reset row is the task's reset(seed=3).
    let mut task = tasks::make("pendulum").unwrap();
    let obs0 = task.reset_obs(Some(3));
    let cells: Vec<f32> = lines[1].split(',').skip(1).take(3).map(|c| c.parse().unwrap()).collect();
    assert_eq!(cells, obs0);
}

#[test]
fn smoothness_of_a_logged_sine_is_the_closed_form_and_printed_last() {
    let tmp = tempfile::tempdir().unwrap();
    // Commands on 0..10 carrying a 0.4-amplitude (on [-1, 1]) sine in bin 8 of 128 samples,
    // next to a constant column.
    let rows: Vec<String> = (0..128)
        .map(|t| {
            let unit = 0.4 * (2.0 * std::f64::consts::PI * 8.0 * t as f64 / 128.0).sin();
            format!("{},{}", 5.0 + 5.0 * unit, 5.0)
        })
        .collect();
    let csv = write(tmp.path(), "m.csv", &format!("motor0,motor1\n{}\n", rows.join("\n")));
    let o = wb(&["smoothness", "--csv", &csv, "--low", "0", "--high", "10", "--rate", "50"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = stdout(&o);
    let last = out.lines().last().unwrap();
    let sm: f64 = last.strip_prefix("Sm ").unwrap().parse().unwrap();
    // Paper convention (default): env units, so dimension 0 is a 2.0-amplitude sine on top of
    // 5 (DC, weight 0): |FFT| = 2·128/2 in bin 8, Sm = 128·(8/63)/64; dimension 1 is constant (0).
    let paper = (128.0 * 8.0 / 63.0 / 64.0) / 2.0;
    assert!((sm - paper).abs() < 1e-5, "{sm} vs {paper}");
    assert!(out.contains("peak 3.175 Hz"), "bin 8 of 64 at 50 Hz is 25·8/63 Hz: {out}");
    // Caps convention: [0, 10] mapped onto [-1, 1], 2/N·|FFT|: 0.4 · 8/63 / 64 for dimension 0.
    let caps = (0.4 * 8.0 / 63.0 / 64.0) / 2.0;
    let o = wb(&["smoothness", "--csv", &csv, "--low", "0", "--high", "10", "--sm-convention", "caps"]);
    let sm: f64 = stdout(&o).lines().last().unwrap().strip_prefix("Sm ").unwrap().parse().unwrap();
    assert!((sm - caps).abs() < 1e-9, "{sm} vs {caps}");
    // --json: both conventions at full precision.
    let o = wb(&["smoothness", "--csv", &csv, "--low", "0", "--high", "10", "--json"]);
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert!((v["paper"]["sm"].as_f64().unwrap() - paper).abs() < 1e-12, "{v}");
    assert!((v["caps"]["sm"].as_f64().unwrap() - caps).abs() < 1e-15, "{v}");
    assert_eq!(v["caps"]["per_dimension"].as_array().unwrap().len(), 2);
    assert_fails_with(&wb(&["smoothness", "--csv", &csv, "--low", "0,1,2"]), "--low has 3 values");
    let bad = write(tmp.path(), "bad.csv", "a\n1\nnan\n3\n4\n");
    assert_fails_with(&wb(&["smoothness", "--csv", &bad]), "line 3 column 1");
}

#[test]
fn train_then_eval_json_reports_the_documented_keys() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("run").display().to_string();
    let o = wb(&[
        "train",
        "--task",
        "pendulum",
        "--steps",
        "512",
        "--set",
        "ppo.n_steps=256",
        "--episodes",
        "2",
        "--out",
        &out,
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    for f in ["config.toml", "metrics.csv", "model.safetensors", "eval.json"] {
        assert!(Path::new(&out).join(f).exists(), "{f} missing");
    }
    let metrics = std::fs::read_to_string(Path::new(&out).join("metrics.csv")).unwrap();
    assert_eq!(metrics.lines().count(), 1 + 2, "header plus one row per iteration");
    assert!(metrics.starts_with("iteration,timesteps,"), "{metrics}");
    let o = wb(&["eval", &out, "--episodes", "3", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    for key in ["return_mean", "return_std", "sm_mean", "sm_std", "sm_caps_mean", "sm_caps_std"] {
        assert!(v[key].is_number(), "{key} missing in {v}");
    }
    // Pendulum's actions are in [-2, 2] and its episodes all 200 steps, so the paper scale is the
    // caps scale times N (|FFT| vs 2/N·|FFT|, and twice the units): exactly 200×.
    let ratio = v["sm_mean"].as_f64().unwrap() / v["sm_caps_mean"].as_f64().unwrap();
    assert!((ratio - 200.0).abs() < 1e-6, "paper/caps = {ratio}");
    assert_eq!(v["episodes"], 3);
    // Finished results are never overwritten.
    assert_fails_with(&wb(&["train", "--steps", "256", "--out", &out]), "already holds a run");
    assert_fails_with(&wb(&["eval", tmp.path().to_str().unwrap()]), "not a run directory");
}

#[test]
fn every_command_has_help_and_tasks_lists_the_registry() {
    for cmd in ["train", "eval", "smoothness", "rollout", "perf", "tasks", "methods", "bench", "report"] {
        let o = wb(&[cmd, "--help"]);
        assert!(o.status.success() && stdout(&o).contains("Usage"), "{cmd} --help");
    }
    let o = wb(&["tasks"]);
    let text = stdout(&o);
    assert!(text.contains("pendulum") && text.contains("reacher") && text.contains("ant"));
    assert!(text.lines().any(|l| l.starts_with("ant") && l.contains(" 27 ") && l.contains(" 8 ")), "{text}");
}

/// One flipped byte in the weights is refused by every command that reads them, by name, instead
/// of giving other numbers or an ONNX file of the damaged weights.
#[test]
fn damaged_weights_are_refused_by_eval_and_export() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("run");
    let out_s = out.display().to_string();
    let o = wb(&[
        "train",
        "--task",
        "pendulum",
        "--steps",
        "256",
        "--set",
        "ppo.n_steps=256",
        "--episodes",
        "1",
        "--out",
        &out_s,
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(wb(&["eval", &out_s, "--episodes", "1"]).status.success(), "the intact run evaluates");
    let model = out.join("model.safetensors");
    let mut bytes = std::fs::read(&model).unwrap();
    let last = bytes.len() - 1;
    bytes[last] ^= 0x01; // inside the last weight's data
    std::fs::write(&model, bytes).unwrap();
    assert_fails_with(&wb(&["eval", &out_s, "--episodes", "1"]), "does not match the sha256");
    let onnx = tmp.path().join("p.onnx");
    assert_fails_with(&wb(&["export", &out_s, "--out", onnx.to_str().unwrap()]), "does not match the sha256");
    assert!(!onnx.exists(), "no ONNX file of the damaged weights");
}
