//! The notebooks in notebooks/ execute headless with the evcxr kernel (scripts/notebooks.sh
//! installs evcxr_jupyter and nbclient into the repository's ignored vendor/ the first time).

#[test]
fn every_notebook_executes_without_error() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let out = std::process::Command::new("bash")
        .arg(root.join("scripts/notebooks.sh"))
        .output()
        .expect("run scripts/notebooks.sh");
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "notebooks failed:\n{stdout}\n{stderr}");
    for name in ["01_train_and_evaluate", "02_compare_methods", "03_inspect_episode"] {
        assert!(stdout.contains(&format!("notebook {name}.ipynb: ok")), "{name} did not run:\n{stdout}");
    }
}
