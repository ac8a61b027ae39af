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

/// A temporary folder holding `text` as its `sweep.toml`.
fn sweep_file(text: &str) -> (tempfile::TempDir, PathBuf) {
    let tmp = tempfile::tempdir().unwrap();
    let sweep = tmp.path().join("sweep.toml");
    std::fs::write(&sweep, text).unwrap();
    (tmp, sweep)
}

/// Block until a cell's `.partial` folder holds its first checkpoint.
fn wait_for_checkpoint(partial: &Path) {
    let start = Instant::now();
    while !partial.join("checkpoint/state.json").exists() {
        assert!(start.elapsed() < Duration::from_secs(120), "no checkpoint was written");
        std::thread::sleep(Duration::from_millis(5));
    }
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

/// The finished cells of a [`SWEEP`] folder, as `method/s<seed>`.
fn finished(out: &Path) -> Vec<String> {
    ["vanilla", "caps"]
        .iter()
        .flat_map(|m| (0..3).map(move |s| format!("{m}/s{s}")))
        .filter(|c| out.join(format!("cells/pendulum/{c}/eval.json")).exists())
        .collect()
}

fn finished_cells(out: &Path) -> usize {
    finished(out).len()
}

#[test]
fn kill_minus_nine_then_resume_gives_the_uninterrupted_numbers() {
    let (tmp, sweep) = sweep_file(SWEEP);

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

const ONE_CELL: &str = r#"
methods = ["vanilla"]
tasks = ["pendulum"]
seeds = [0]
eval_episodes = 4
set = ["ppo.n_steps=256", "checkpoint_every=2"]
[budgets]
pendulum = 30720
"#;

#[test]
fn a_cell_killed_mid_training_resumes_from_its_checkpoint_bitwise() {
    let (tmp, sweep) = sweep_file(ONE_CELL);
    let straight = tmp.path().join("straight");
    assert!(bench(&sweep, &straight).status().unwrap().success());

    let killed = tmp.path().join("killed");
    let partial = killed.join("cells/pendulum/vanilla/s0.partial");
    let mut child = bench(&sweep, &killed).process_group(0).spawn().unwrap();
    wait_for_checkpoint(&partial);
    std::thread::sleep(Duration::from_millis(100));
    Command::new("kill").args(["-9", "--", &format!("-{}", child.id())]).status().unwrap();
    let _ = child.wait();
    let cell = killed.join("cells/pendulum/vanilla/s0");
    assert!(!cell.exists(), "the kill must land before the cell finishes");
    assert!(partial.join("checkpoint").is_dir() || partial.join("checkpoint.old").is_dir(), "no checkpoint kept");

    assert!(bench(&sweep, &killed).status().unwrap().success(), "resume");
    let log = std::fs::read_to_string(killed.join("logs/pendulum__vanilla__s0.log")).unwrap();
    assert!(log.contains("resuming"), "the cell started over instead of resuming: {log}");
    let cell_file = |d: &Path, file: &str| std::fs::read(d.join("cells/pendulum/vanilla/s0").join(file)).unwrap();
    for file in ["model.safetensors", "eval.json", "config.toml"] {
        assert!(cell_file(&killed, file) == cell_file(&straight, file), "{file} differs from the uninterrupted cell's");
    }
    // The manifests agree but on metrics.csv, whose fps column is wall clock.
    let entries = |d: &Path| {
        let mut m: serde_json::Value = serde_json::from_slice(&cell_file(d, "manifest.json")).unwrap();
        m["files"].as_object_mut().unwrap().remove("metrics.csv").expect("metrics.csv is recorded");
        m
    };
    assert_eq!(entries(&killed), entries(&straight));
    // metrics.csv row by row, but for `fps` (wall clock): every iteration once, the same numbers.
    let rows = |d: &Path| -> Vec<Vec<String>> {
        let text = String::from_utf8(cell_file(d, "metrics.csv")).unwrap();
        let mut lines = text.lines().map(|l| l.split(',').map(String::from).collect::<Vec<_>>());
        let header = lines.next().unwrap();
        let fps = header.iter().position(|h| h == "fps").unwrap();
        std::iter::once(header)
            .chain(lines)
            .map(|mut r| {
                r.remove(fps);
                r
            })
            .collect()
    };
    assert_eq!(rows(&killed), rows(&straight), "metrics.csv differs beyond fps");
    let left: Vec<String> = std::fs::read_dir(killed.join("cells/pendulum/vanilla"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(left, ["s0"], "the partial folder and the lock are gone");

    // The manifest holds sha256sum's hash of each file, and a cell that keeps only the hash of
    // its weights (left out of a repository) still counts as finished.
    let manifest: serde_json::Value = serde_json::from_slice(&cell_file(&killed, "manifest.json")).unwrap();
    for file in ["model.safetensors", "eval.json", "config.toml", "metrics.csv"] {
        let sum = Command::new("sha256sum").arg(killed.join("cells/pendulum/vanilla/s0").join(file)).output().unwrap();
        let hash = manifest["files"][file].as_str().unwrap_or_else(|| panic!("{file} is not in the manifest"));
        assert!(String::from_utf8_lossy(&sum.stdout).starts_with(hash), "{file}: not its sha256");
    }
    std::fs::remove_file(killed.join("cells/pendulum/vanilla/s0/model.safetensors")).unwrap();
    assert!(bench(&sweep, &killed).status().unwrap().success());
    assert!(!killed.join("cells/pendulum/vanilla/s0/model.safetensors").exists(), "the cell was trained again");
}

#[test]
fn a_damaged_finished_cell_is_trained_again_to_the_same_bytes() {
    let tmp = tempfile::tempdir().unwrap();
    let sweep = tmp.path().join("sweep.toml");
    std::fs::write(&sweep, ONE_CELL.replace("pendulum = 30720", "pendulum = 2048")).unwrap();
    let out = tmp.path().join("sweep");
    assert!(bench(&sweep, &out).status().unwrap().success());
    let cell = out.join("cells/pendulum/vanilla/s0");
    let read = |f: &str| std::fs::read(cell.join(f)).unwrap();
    let (eval, model) = (read("eval.json"), read("model.safetensors"));

    let log = || std::fs::read_to_string(out.join("logs/pendulum__vanilla__s0.log")).unwrap();
    let flip = |f: &str| {
        let mut bytes = read(f);
        let at = bytes.len() / 2;
        bytes[at] ^= 0x01;
        std::fs::write(cell.join(f), bytes).unwrap();
    };

    // A truncated evaluation, or one flipped byte in it: the weights verify, so the cell is
    // evaluated again (not trained) to the same bytes, and the log says why.
    std::fs::write(cell.join("eval.json"), &eval[..eval.len() / 2]).unwrap();
    assert!(bench(&sweep, &out).status().unwrap().success(), "the resume stopped on the damaged cell");
    assert!(read("eval.json") == eval && read("model.safetensors") == model);
    flip("eval.json");
    let verify = Command::new(workbench_exe()).arg("verify").arg(&out).output().unwrap();
    let listed = String::from_utf8_lossy(&verify.stdout);
    assert!(
        !verify.status.success() && listed.contains("DAMAGED") && listed.contains("eval.json: its sha256"),
        "{listed}"
    );
    // The report reads no number from it, and says which cell and file.
    let report = Command::new(workbench_exe()).arg("report").arg(&out).arg("--out").arg(tmp.path().join("r")).output();
    let err = String::from_utf8_lossy(&report.as_ref().unwrap().stderr).into_owned();
    assert!(!report.unwrap().status.success() && err.contains("pendulum/vanilla/s0 (damaged: eval.json"), "{err}");
    assert!(bench(&sweep, &out).status().unwrap().success());
    assert!(
        log().contains("eval.json: its sha256 does not match") && log().contains("evaluating it again"),
        "{}",
        log()
    );
    assert!(read("eval.json") == eval && read("model.safetensors") == model, "re-evaluated to other bytes");
    let verify = Command::new(workbench_exe()).arg("verify").arg(&out).output().unwrap();
    assert!(verify.status.success(), "{}", String::from_utf8_lossy(&verify.stdout));

    // A flipped byte in the configuration: trained again, to the same bytes.
    flip("config.toml");
    assert!(bench(&sweep, &out).status().unwrap().success());
    assert!(read("eval.json") == eval && read("model.safetensors") == model);

    // One flipped byte in the weights: the cell is not counted as done.
    let mut damaged = model.clone();
    let last = damaged.len() - 1;
    damaged[last] ^= 0x01;
    std::fs::write(cell.join("model.safetensors"), damaged).unwrap();
    assert!(bench(&sweep, &out).status().unwrap().success());
    assert!(read("model.safetensors") == model, "the damaged weights were kept");
}

#[test]
fn a_diverging_cell_fails_with_its_reason_the_others_finish_and_the_report_says_so() {
    let tmp = tempfile::tempdir().unwrap();
    let sweep = tmp.path().join("sweep.toml");
    // A learning rate of 3 blows the policy up within a few iterations (workbench/tests/resume.rs).
    let text = ONE_CELL.replace("pendulum = 30720", "pendulum = 8192").replace("n_steps=256", "n_steps=512")
        + "[grid]\n\"ppo.learning_rate\" = [3.0, 0.0003]\n";
    std::fs::write(&sweep, text).unwrap();
    let out = tmp.path().join("sweep");
    assert!(!bench(&sweep, &out).status().unwrap().success(), "a failed cell fails the sweep command");
    let cells = out.join("cells/pendulum");
    assert!(cells.join("vanilla@ppo.learning_rate=0.0003/s0/eval.json").exists(), "the other cell finished");
    let failed = std::fs::read_to_string(cells.join("vanilla@ppo.learning_rate=3.0/s0.failed")).unwrap();
    assert!(failed.contains("iteration ") && failed.contains("NaN"), "{failed}");
    let report = Command::new(workbench_exe()).arg("report").arg(&out).arg("--out").arg(tmp.path().join("r")).output();
    assert!(report.unwrap().status.success());
    let md = std::fs::read_to_string(tmp.path().join("r/report.md")).unwrap();
    assert!(md.contains("vanilla@ppo.learning_rate=3.0/s0 (failed: iteration "), "{md}");
}

/// The processes whose command line names `path` (a test's own temporary folder).
fn processes_naming(path: &Path) -> Vec<u32> {
    let needle = path.to_string_lossy().into_owned();
    std::fs::read_dir("/proc")
        .unwrap()
        .filter_map(|e| e.ok()?.file_name().to_str()?.parse::<u32>().ok())
        .filter(|pid| {
            std::fs::read(format!("/proc/{pid}/cmdline"))
                .is_ok_and(|c| String::from_utf8_lossy(&c).replace('\0', " ").contains(&needle))
        })
        .collect()
}

#[test]
fn killing_bench_alone_ends_its_cell_and_a_logged_sweep_says_how_far_each_cell_is() {
    let (tmp, sweep) = sweep_file(ONE_CELL);
    let out = tmp.path().join("out");
    let partial = out.join("cells/pendulum/vanilla/s0.partial");
    let mut child = bench(&sweep, &out).spawn().unwrap();
    wait_for_checkpoint(&partial);
    // Only `bench`, as `kill <pid>` or a closed terminal would: its cell process must follow.
    child.kill().unwrap();
    let _ = child.wait();
    let cell = out.join("cells/pendulum/vanilla");
    let start = Instant::now();
    while !processes_naming(&cell).is_empty() {
        assert!(start.elapsed() < Duration::from_secs(10), "the cell process trains on after its sweep was killed");
        std::thread::sleep(Duration::from_millis(20));
    }
    assert!(!cell.join("s0").exists(), "the kill must land before the cell finishes");

    // Run again with stderr to a pipe (a log, a Slurm output file): plain lines, no bars.
    let run = bench(&sweep, &out).stderr(Stdio::piped()).output().unwrap();
    let err = String::from_utf8(run.stderr).unwrap();
    assert!(run.status.success(), "{err}");
    assert!(err.contains("[1/1] pendulum vanilla s0: training 30720 steps\n"), "{err}");
    assert!(err.lines().any(|l| l.starts_with("[1/1] pendulum vanilla s0: return ")), "{err}");
    // Each progress line names the cell and a share that only grows.
    let shares: Vec<u64> = err
        .lines()
        .filter_map(|l| l.strip_prefix("  pendulum vanilla s0: "))
        .filter(|l| l.contains(" steps ("))
        .map(|l| l.split(" steps (").nth(1).unwrap().split(' ').next().unwrap().parse().unwrap())
        .collect();
    assert!(shares.windows(2).all(|w| w[0] < w[1]), "{err}");
    assert!(!err.contains('\r') && !err.contains("\u{1b}["), "terminal control codes in a log: {err}");
}

#[test]
fn a_slice_of_a_sweep_runs_only_its_cells_and_the_whole_sweep_finishes_the_rest() {
    let (tmp, sweep) = sweep_file(SWEEP);
    let out = tmp.path().join("out");
    let slice = bench(&sweep, &out).args(["--methods", "caps", "--seeds", "1,2"]).output().unwrap();
    assert!(slice.status.success(), "{}", String::from_utf8_lossy(&slice.stderr));
    assert_eq!(finished(&out), ["caps/s1", "caps/s2"]);
    // A name that is not the sweep's is an error that names the flag and the choices, and runs nothing.
    let typo = bench(&sweep, &out).args(["--tasks", "pendulumm"]).stderr(Stdio::piped()).output().unwrap();
    let err = String::from_utf8_lossy(&typo.stderr);
    assert!(
        !typo.status.success() && err.contains("--tasks pendulumm: not in the sweep, whose tasks are pendulum"),
        "{err}"
    );
    let bad_seed = bench(&sweep, &out).args(["--seeds", "7"]).stderr(Stdio::piped()).output().unwrap();
    assert!(String::from_utf8_lossy(&bad_seed.stderr).contains("--seeds 7: not in the sweep, whose seeds are 0, 1, 2"));
    assert_eq!(finished(&out), ["caps/s1", "caps/s2"]);
    // The whole sweep then runs the other four and ends with the numbers of a sweep never sliced.
    assert!(bench(&sweep, &out).status().unwrap().success());
    let whole = tmp.path().join("whole");
    assert!(bench(&sweep, &whole).status().unwrap().success());
    assert_eq!(cell_results(&out), cell_results(&whole));
}

/// `dst` as a clone of the sweep folder `src` would have it: every file but the weights
/// (which `results/*/.gitignore` keeps out of git).
fn copy_without_weights(src: &Path, dst: &Path) {
    std::fs::create_dir_all(dst).unwrap();
    for e in std::fs::read_dir(src).unwrap() {
        let e = e.unwrap();
        let to = dst.join(e.file_name());
        if e.file_type().unwrap().is_dir() {
            copy_without_weights(&e.path(), &to);
        } else if e.file_name() != "model.safetensors" {
            std::fs::copy(e.path(), to).unwrap();
        }
    }
}

#[test]
fn a_clone_without_the_weights_redraws_the_spectra_the_report_kept() {
    let (tmp, sweep) = sweep_file(&SWEEP.replace("seeds = [0, 1, 2]", "seeds = [0]").replace("12288", "2048"));
    let out = tmp.path().join("sweep");
    assert!(bench(&sweep, &out).status().unwrap().success());
    let svg = |d: &Path| std::fs::read_to_string(d.join("plots/spectrum_pendulum.svg")).ok();
    let drawn = svg(&out).expect("a sweep with its weights draws the spectrum");
    assert!(drawn.contains("caps (s0)") && drawn.contains("vanilla (s0)"), "both methods drawn");
    let report = |d: &Path| {
        let o = Command::new(workbench_exe()).arg("report").arg(d).output().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        String::from_utf8_lossy(&o.stderr).into_owned()
    };

    let clone = tmp.path().join("clone");
    copy_without_weights(&out, &clone);
    std::fs::remove_file(clone.join("plots/spectrum_pendulum.svg")).ok();
    report(&clone);
    assert_eq!(svg(&clone).as_deref(), Some(drawn.as_str()), "redrawn from spectra.json, byte for byte");

    // A kept spectrum of other weights is not used: the cell is left out, and said so.
    let kept = clone.join("plots/spectra.json");
    let text = std::fs::read_to_string(&kept).unwrap();
    let manifest = std::fs::read_to_string(out.join("cells/pendulum/caps/s0/manifest.json")).unwrap();
    let caps_hash = manifest.split("\"model.safetensors\": \"").nth(1).unwrap().split('"').next().unwrap();
    std::fs::write(&kept, text.replace(caps_hash, &"0".repeat(64))).unwrap();
    let said = report(&clone);
    let redrawn = svg(&clone).unwrap();
    assert!(redrawn.contains("vanilla (s0)") && !redrawn.contains("caps (s0)"), "only the matching spectrum drawn");
    assert!(said.contains("spectrum of pendulum/caps/s0 left out"), "{said}");
}
