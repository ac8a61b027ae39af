//! Action filters in a sweep (`[filters]`): eval-time filter cells from a trained cell's
//! weights, train-time filter cells, both bitwise reproducible; the report lists them with their
//! delay; `eval --set task.action_filter` gives a filter cell's figures; `export` refuses a
//! policy trained with a filter.

use std::path::Path;
use std::process::Command;

const SWEEP: &str = r#"
methods = ["vanilla"]
tasks = ["pendulum"]
seeds = [0]
eval_episodes = 3
set = ["ppo.n_steps=256"]
[budgets]
pendulum = 1024
[filters]
eval = [{ kind = "ema", alpha = 0.3 }, { kind = "butterworth", order = 2, cutoff_hz = 3.0 }]
train = [{ kind = "ema", alpha = 0.5 }]
"#;

fn wb(args: &[&str]) -> (bool, String, String) {
    let o = Command::new(env!("CARGO_BIN_EXE_workbench")).args(args).output().unwrap();
    (
        o.status.success(),
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

fn eval_of(dir: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("eval.json")).unwrap()).unwrap()
}

#[test]
fn filter_cells_are_evaluated_reproduced_reported_and_refused_by_export() {
    let tmp = tempfile::tempdir().unwrap();
    let sweep = tmp.path().join("sweep.toml");
    std::fs::write(&sweep, SWEEP).unwrap();
    let (a, b) = (tmp.path().join("a"), tmp.path().join("b"));
    for out in [&a, &b] {
        let (ok, _, err) =
            wb(&["bench", "--sweep", sweep.to_str().unwrap(), "--out", out.to_str().unwrap(), "--jobs", "1"]);
        assert!(ok, "{err}");
    }
    let cells = |d: &Path| d.join("cells/pendulum");
    for variant in ["vanilla", "vanilla+ema(0.3)", "vanilla+butter(2,3Hz)", "vanilla+trained-ema(0.5)"] {
        for file in ["eval.json", "model.safetensors", "config.toml"] {
            let f = format!("{variant}/s0/{file}");
            let (x, y) = (std::fs::read(cells(&a).join(&f)), std::fs::read(cells(&b).join(&f)));
            assert!(x.is_ok() && x.ok() == y.ok(), "{f}: missing, or not bitwise the same in two sweeps");
        }
    }
    // The eval-time cells hold the base policy; the filter changes what the actuators get.
    let base = cells(&a).join("vanilla/s0");
    let ema = cells(&a).join("vanilla+ema(0.3)/s0");
    assert_eq!(
        std::fs::read(base.join("model.safetensors")).unwrap(),
        std::fs::read(ema.join("model.safetensors")).unwrap()
    );
    assert_ne!(eval_of(&base)["sm_mean"], eval_of(&ema)["sm_mean"]);
    // `eval --set` on the base cell is the filter cell's evaluation.
    let (ok, out, err) = wb(&[
        "eval",
        base.to_str().unwrap(),
        "--episodes",
        "3",
        "--json",
        "--set",
        "task.action_filter={kind=\"ema\",alpha=0.3}",
    ]);
    assert!(ok, "{err}");
    let printed: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(printed["return_mean"], eval_of(&ema)["return_mean"]);
    assert_eq!(printed["sm_mean"], eval_of(&ema)["sm_mean"]);
    // The report lists the filters with their delay (EMA 0.3 at 20 Hz: 0.7/0.3 steps, 117 ms).
    let report = std::fs::read_to_string(a.join("report.md")).unwrap();
    assert!(report.contains("## Action filters"), "{report}");
    assert!(report.contains("| pendulum | vanilla+ema(0.3) | ema(0.3) | evaluation only | 117 |"), "{report}");
    assert!(
        report.contains("| pendulum | vanilla+trained-ema(0.5) | ema(0.5) | training and evaluation | 50 |"),
        "{report}"
    );
    // Export refuses the policy trained with a filter, and takes the others.
    let onnx = tmp.path().join("p.onnx");
    let trained = cells(&a).join("vanilla+trained-ema(0.5)/s0");
    let (ok, _, err) = wb(&["export", trained.to_str().unwrap(), "--out", onnx.to_str().unwrap()]);
    assert!(!ok && err.contains("action_filter") && !onnx.exists(), "{err}");
    let (ok, _, err) = wb(&["export", base.to_str().unwrap(), "--out", onnx.to_str().unwrap()]);
    assert!(ok, "{err}");
    // One report over two sweeps holding the same runs takes each cell once; other results
    // under one cell name are refused.
    let both = tmp.path().join("both");
    let (ok, _, err) = wb(&["report", a.to_str().unwrap(), b.to_str().unwrap(), "--out", both.to_str().unwrap()]);
    assert!(ok, "{err}");
    let table = std::fs::read_to_string(both.join("report.md")).unwrap();
    assert!(table.lines().any(|l| l.starts_with("| vanilla | 1 |")), "{table}");
    let other = tmp.path().join("other.toml");
    std::fs::write(&other, SWEEP.replace("pendulum = 1024", "pendulum = 512")).unwrap();
    let c = tmp.path().join("c");
    let (ok, _, err) = wb(&["bench", "--sweep", other.to_str().unwrap(), "--out", c.to_str().unwrap(), "--jobs", "1"]);
    assert!(ok, "{err}");
    let (ok, _, err) = wb(&["report", a.to_str().unwrap(), c.to_str().unwrap(), "--out", both.to_str().unwrap()]);
    assert!(!ok && err.contains("more than one of the sweep directories"), "{err}");
    // A sweep naming a filter the task's control rate cannot take is refused before it runs.
    std::fs::write(&sweep, SWEEP.replace("cutoff_hz = 3.0", "cutoff_hz = 15.0")).unwrap();
    let (ok, _, err) =
        wb(&["bench", "--sweep", sweep.to_str().unwrap(), "--out", tmp.path().join("d").to_str().unwrap()]);
    assert!(!ok && err.contains("cutoff_hz") && err.contains("filters.eval"), "{err}");
}
