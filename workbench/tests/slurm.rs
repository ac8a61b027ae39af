//! `bench --backend slurm` on a real single-node Slurm (Debian's slurm-wlm + munge, installed
//! and started by scripts/slurm-local.sh, stopped after). Where the packages cannot be
//! installed the script says SKIP and this test reports the skip — nowhere else.
//!
//! The sweep lives under a folder with spaces, quotes and `$(…)` in its name. Mid-run, one
//! array task's cell process is killed (the task runs it again, and it resumes from its
//! checkpoint) and another task is requeued as Slurm does on a lost node (it runs again later
//! and resumes); the sweep still ends with the local backend's results, byte for byte.

use std::path::{Path, PathBuf};
use std::process::Command;

fn script() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../scripts/slurm-local.sh")
}

/// Stops the daemons however the test ends.
struct Cluster;
impl Drop for Cluster {
    fn drop(&mut self) {
        let _ = Command::new("bash").arg(script()).arg("stop").status();
    }
}

const SWEEP: &str = r#"
methods = ["vanilla", "lipsnet+caps"]
tasks = ["pendulum"]
seeds = [0, 1]
eval_episodes = 3
set = ["ppo.n_steps=256", "checkpoint_every=1"]
[budgets]
pendulum = 8192
"#;

/// The cell of the first `.partial/checkpoint` to appear under `cells` (a cell mid-run), other
/// than `not`.
fn wait_for_checkpoint(cells: &Path, not: Option<&Path>) -> PathBuf {
    for _ in 0..3000 {
        for method in ["vanilla", "lipsnet+caps"] {
            for s in 0..2 {
                let cell = cells.join(format!("pendulum/{method}/s{s}"));
                if Some(cell.as_path()) != not && cell.with_file_name(format!("s{s}.partial/checkpoint")).exists() {
                    return cell;
                }
            }
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    panic!("no cell under {} wrote a checkpoint", cells.display());
}

/// The pid of the `workbench cell` process training `cell`.
fn cell_process(cell: &Path) -> Option<u32> {
    std::fs::read_dir("/proc").ok()?.filter_map(|e| e.ok()).find_map(|e| {
        let pid: u32 = e.file_name().to_str()?.parse().ok()?;
        let cmdline = std::fs::read(e.path().join("cmdline")).ok()?;
        let args: Vec<&[u8]> = cmdline.split(|b| *b == 0).collect();
        let trains_it = args.get(1) == Some(&&b"cell"[..])
            && args.windows(2).any(|w| w[0] == b"--out" && w[1] == cell.as_os_str().as_encoded_bytes());
        trains_it.then_some(pid)
    })
}

#[test]
fn slurm_job_array_trains_every_cell_like_the_local_backend() {
    let start = Command::new("bash").arg(script()).arg("start").output().expect("run slurm-local.sh");
    let said = String::from_utf8_lossy(&start.stdout).into_owned();
    if start.status.code() == Some(3) {
        eprintln!("{}", said.lines().find(|l| l.starts_with("SKIP:")).unwrap_or("SKIP: Slurm could not be installed"));
        return;
    }
    let _cluster = Cluster;
    assert!(start.status.success(), "slurm did not start:\n{said}\n{}", String::from_utf8_lossy(&start.stderr));

    let tmp = tempfile::tempdir().unwrap();
    let sweep = tmp.path().join("sweep.toml");
    std::fs::write(&sweep, SWEEP).unwrap();
    let run = |backend: &str, out: &Path| {
        let o = Command::new(env!("CARGO_BIN_EXE_workbench"))
            .args([
                "bench",
                "--sweep",
                sweep.to_str().unwrap(),
                "--out",
                out.to_str().unwrap(),
                "--backend",
                backend,
                "--wait",
            ])
            .output()
            .unwrap();
        assert!(o.status.success(), "{backend}: {}", String::from_utf8_lossy(&o.stderr));
        String::from_utf8_lossy(&o.stderr).into_owned()
    };
    let slurm_out = tmp.path().join("slurm a b$(touch pwned) it's");
    let slurm_run = {
        let (sweep, out) = (sweep.clone(), slurm_out.clone());
        std::thread::spawn(move || {
            let o = Command::new(env!("CARGO_BIN_EXE_workbench"))
                .arg("bench")
                .arg("--sweep")
                .arg(&sweep)
                .arg("--out")
                .arg(&out)
                .args(["--backend", "slurm", "--wait"])
                .output()
                .unwrap();
            (o.status.success(), String::from_utf8_lossy(&o.stderr).into_owned())
        })
    };
    let cells = slurm_out.join("cells");
    // A cell process killed on its node: its array task runs it again.
    let killed = wait_for_checkpoint(&cells, None);
    let pid = cell_process(&killed).unwrap_or_else(|| panic!("no process trains {}", killed.display()));
    assert!(Command::new("kill").args(["-9", &pid.to_string()]).status().unwrap().success());
    // A task requeued as on a lost node: Slurm runs it again later.
    let requeued = wait_for_checkpoint(&cells, Some(&killed));
    let table = std::fs::read_to_string(slurm_out.join("slurm/cells.tsv")).unwrap();
    let index = table.lines().find(|l| l.ends_with(requeued.to_str().unwrap())).unwrap().split('\t').next().unwrap();
    let squeue = Command::new("squeue").args(["-h", "-n", "workbench-sweep", "-o", "%A"]).output().unwrap();
    let job =
        String::from_utf8_lossy(&squeue.stdout).lines().next().expect("the array job is queued").trim().to_string();
    let requeue = Command::new("scontrol").args(["requeue", &format!("{job}_{index}")]).output().unwrap();
    assert!(requeue.status.success(), "scontrol requeue: {}", String::from_utf8_lossy(&requeue.stderr));
    let (ok, said) = slurm_run.join().unwrap();
    assert!(ok, "slurm: {said}");
    assert!(said.contains("submitted job array"), "{said}");
    assert!(slurm_out.join("slurm/array.sbatch").exists());
    let logs: String = std::fs::read_dir(slurm_out.join("logs"))
        .unwrap()
        .map(|e| std::fs::read_to_string(e.unwrap().path()).unwrap_or_default())
        .collect();
    assert!(logs.contains(&format!("workbench cell for {} was killed by signal 9", killed.display())), "{logs}");
    assert!(logs.contains(&format!("resuming {}.partial from iteration", killed.display())), "{logs}");
    assert!(logs.contains(&format!("resuming {}.partial from iteration", requeued.display())), "{logs}");
    assert!(!tmp.path().join("pwned").exists() && !Path::new("pwned").exists(), "a path ran as shell");
    let local_out = tmp.path().join("local");
    run("local", &local_out);
    for m in ["vanilla", "lipsnet+caps"] {
        for s in 0..2 {
            let f = format!("cells/pendulum/{m}/s{s}/eval.json");
            let a = std::fs::read_to_string(slurm_out.join(&f)).unwrap_or_else(|_| panic!("slurm cell {f} missing"));
            assert_eq!(a, std::fs::read_to_string(local_out.join(&f)).unwrap(), "{f}: slurm and local differ");
        }
    }
    assert_eq!(
        std::fs::read_to_string(slurm_out.join("results.csv")).unwrap(),
        std::fs::read_to_string(local_out.join("results.csv")).unwrap()
    );
    // Submitting the finished sweep again submits nothing.
    let again = run("slurm", &slurm_out);
    assert!(again.contains("nothing to submit"), "{again}");
}
