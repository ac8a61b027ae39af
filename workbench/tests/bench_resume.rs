//! Sweeps survive kill -9: a killed and resumed sweep ends with exactly the numbers of an
//! uninterrupted one, and resuming a finished sweep does nothing.

use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const SWEEP: &str = r#"
methods = ["vanilla", "caps"]
tasks = ["pendulum"]
seeds = [0, 1, 2]
eval_episodes = 4
set = ["ppo.n_steps=512"]
[budgets]
pendulum = 12288
"#;

fn bench(sweep: &Path, out: &Path) -> Command {
    let mut c = Command::new(workbench_exe());
    c.args(["bench", "--sweep", sweep.to_str().unwrap(), "--out", out.to_str().unwrap(), "--jobs", "2"]);
    c.stdout(Stdio::null()).stderr(Stdio::null());
    c
}

fn workbench_exe() -> PathBuf {
    PathBuf::from(env!("CARGO_BIN_EXE_workbench"))
}

fn cell_results(out: &Path) -> Vec<(String, String)> {
    let mut v = Vec::new();
    for m in ["vanilla", "caps"] {
        for s in 0..3 {
            let p = out.join(format!("cells/pendulum/{m}/s{s}/eval.json"));
            v.push((
                format!("{m}/s{s}"),
                std::fs::read_to_string(&p).unwrap_or_else(|_| panic!("missing {}", p.display())),
            ));
        }
    }
    v
}

fn finished_cells(out: &Path) -> usize {
    ["vanilla", "caps"]
        .iter()
        .flat_map(|m| (0..3).map(move |s| (m, s)))
        .filter(|(m, s)| out.join(format!("cells/pendulum/{m}/s{s}/eval.json")).exists())
        .count()
}

#[test]
fn kill_minus_nine_then_resume_gives_the_uninterrupted_numbers() {
    let tmp = tempfile::tempdir().unwrap();
    let sweep = tmp.path().join("sweep.toml");
    std::fs::write(&sweep, SWEEP).unwrap();

    let straight = tmp.path().join("straight");
    assert!(bench(&sweep, &straight).status().unwrap().success());

    let killed = tmp.path().join("killed");
    let mut child = bench(&sweep, &killed).process_group(0).spawn().unwrap();
    let start = Instant::now();
    while finished_cells(&killed) == 0 {
        assert!(start.elapsed() < Duration::from_secs(300), "no cell finished");
        std::thread::sleep(Duration::from_millis(20));
    }
    // Kill the whole group (bench and its cell processes) mid-sweep.
    let pgid = child.id();
    Command::new("kill").args(["-9", "--", &format!("-{pgid}")]).status().unwrap();
    let _ = child.wait();
    let after_kill = finished_cells(&killed);
    assert!(after_kill < 6, "the kill must land before the sweep ends (finished {after_kill})");

    assert!(bench(&sweep, &killed).status().unwrap().success(), "resume");
    assert_eq!(cell_results(&killed), cell_results(&straight), "resumed sweep differs from the uninterrupted one");
    let report = |d: &Path| std::fs::read_to_string(d.join("results.csv")).unwrap();
    assert_eq!(report(&killed), report(&straight));
    for fig in ["curves", "scatter", "bars_sm", "bars_return", "spectrum"] {
        for ext in ["png", "svg"] {
            let f = killed.join(format!("plots/{fig}_pendulum.{ext}"));
            assert!(std::fs::metadata(&f).map(|m| m.len() > 1000).unwrap_or(false), "{} missing or empty", f.display());
        }
    }
    assert!(std::fs::read_to_string(killed.join("report.md")).unwrap().contains("| caps | 3 |"));

    // Resuming a finished sweep trains nothing: no cell file changes.
    let stamp =
        |d: &Path| std::fs::metadata(d.join("cells/pendulum/caps/s2/model.safetensors")).unwrap().modified().unwrap();
    let before = stamp(&killed);
    let t = Instant::now();
    assert!(bench(&sweep, &killed).status().unwrap().success());
    assert_eq!(stamp(&killed), before);
    assert!(t.elapsed() < Duration::from_secs(10), "a finished sweep must not retrain");

    // The resume removed the partial folders the killed cell processes left.
    for m in ["vanilla", "caps"] {
        for e in std::fs::read_dir(killed.join(format!("cells/pendulum/{m}"))).unwrap() {
            let name = e.unwrap().file_name().to_string_lossy().into_owned();
            assert!(!name.contains(".partial-"), "stale partial folder {name}");
        }
    }
}
