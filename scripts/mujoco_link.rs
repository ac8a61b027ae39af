//! Build script shared by every package that links MuJoCo (see `build = ...` in their manifests).
//!
//! mujoco-rs links `libmujoco.so` from `MUJOCO_DYNAMIC_LINK_DIR` (set in .cargo/config.toml);
//! this script checks that the library there is the pinned 3.17.0 build and bakes its folder into
//! the rpath of this package's binaries and tests, so they load it without LD_LIBRARY_PATH.
use std::path::PathBuf;
use std::process::Command;

const SHA256: &str = "23496b023ee80fb61ab71167e94bc649f9941710fde96b18bb8204fb332523ad";
const FIX: &str = "run `./wb setup` (or scripts/setup-mujoco.sh) from the repository root";

fn main() {
    println!("cargo::rerun-if-env-changed=MUJOCO_DYNAMIC_LINK_DIR");
    let Ok(dir) = std::env::var("MUJOCO_DYNAMIC_LINK_DIR") else {
        panic!("MUJOCO_DYNAMIC_LINK_DIR is not set; build from inside the repository (its .cargo/config.toml sets it)");
    };
    let lib = PathBuf::from(&dir).join("libmujoco.so.3.17.0");
    println!("cargo::rerun-if-changed={}", lib.display());
    if !lib.is_file() {
        panic!("MuJoCo library missing: {} does not exist; {FIX}", lib.display());
    }
    // sha256sum is in coreutils; a missing tool only skips the check, the version assert in
    // mujoco-rs still catches a wrong library at run time.
    if let Ok(out) = Command::new("sha256sum").arg(&lib).output() {
        let text = String::from_utf8_lossy(&out.stdout);
        let got = text.split_whitespace().next().unwrap_or("");
        if out.status.success() && got != SHA256 {
            panic!("MuJoCo library at {} has sha256 {got}, expected {SHA256}; {FIX}", lib.display());
        }
    }
    println!("cargo::rustc-link-arg=-Wl,-rpath,{dir}");
}
