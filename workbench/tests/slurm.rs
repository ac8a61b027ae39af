//! `bench --backend slurm` on a real single-node Slurm (Debian's slurm-wlm + munge, installed
//! and started by scripts/slurm-local.sh, stopped after). Where the packages cannot be
//! installed the script says SKIP and this test reports the skip — nowhere else.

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
set = ["ppo.n_steps=256"]
[budgets]
pendulum = 1024
"#;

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
    let slurm_out = tmp.path().join("slurm");
    let said = run("slurm", &slurm_out);
    assert!(said.contains("submitted job array"), "{said}");
    assert!(slurm_out.join("slurm/array.sbatch").exists());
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
