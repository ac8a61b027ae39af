//! The files of a run directory by name, and the one way they are written: atomically and
//! durably. `run` (which writes and reads runs) and `manifest` (which records their hashes)
//! both build on it.

use anyhow::{Context, Result};
use std::path::Path;

pub const CONFIG: &str = "config.toml";
pub const METRICS: &str = "metrics.csv";
pub const MODEL: &str = "model.safetensors";
/// `sha256sum`'s line for [`MODEL`], which runs from before manifests keep beside it; `run::load`
/// checks it.
pub const MODEL_SHA256: &str = "model.sha256";
pub const EVAL: &str = "eval.json";
/// `workbench deploy`'s summary (held-out dynamics), when it has been run.
pub const DEPLOY: &str = "deploy.json";
pub const CHECKPOINT: &str = "checkpoint";
/// Domain-randomisation draws, one row per training episode: iteration it began in, env, values.
pub const DRAWS: &str = "randomization.csv";

/// Write `contents` to `path` atomically and durably: a temporary file in the same folder,
/// synced, renamed into place, then the folder synced (SQLite's order), so that after a crash or
/// a power loss `path` holds either its old bytes or all of the new ones.
pub fn write_atomic(path: &Path, contents: &[u8]) -> Result<()> {
    let tmp = path.with_extension(format!("{}.partial", path.extension().and_then(|e| e.to_str()).unwrap_or("")));
    let written = std::fs::File::create(&tmp).and_then(|mut f| {
        std::io::Write::write_all(&mut f, contents)?;
        f.sync_all()
    });
    if let Err(e) = written {
        let _ = std::fs::remove_file(&tmp);
        return Err(e).with_context(|| format!("cannot write {}", tmp.display()));
    }
    move_into_place(&tmp, path)
}

/// Rename the synced file `tmp` onto `path` and sync their folder, so that the rename survives a
/// power loss.
pub fn move_into_place(tmp: &Path, path: &Path) -> Result<()> {
    std::fs::rename(tmp, path).with_context(|| format!("cannot move {} into place", path.display()))?;
    let dir = path.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."));
    std::fs::File::open(dir)
        .and_then(|d| d.sync_all())
        .with_context(|| format!("cannot sync the folder {}", dir.display()))
}
