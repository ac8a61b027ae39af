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

/// A failure of the storage itself rather than of the run: the disk or quota is full, the
/// folder is read-only, or the user may not write there. Freeing room or fixing permissions
/// and running the same command again continues, so a sweep stops starting cells on it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StorageFault {
    Full,
    ReadOnly,
    Denied,
}

/// The exit status of a command that stopped on a [`StorageFault`] (`EX_IOERR` of sysexits.h),
/// so that `bench` can tell it from a failed run.
pub const STORAGE_EXIT: i32 = 74;

impl StorageFault {
    /// The storage fault behind `e`, if an I/O error in its chain is one.
    pub fn of(e: &anyhow::Error) -> Option<Self> {
        e.chain().filter_map(|c| c.downcast_ref::<std::io::Error>()).find_map(|io| match io.raw_os_error()? {
            libc::ENOSPC | libc::EDQUOT => Some(Self::Full),
            libc::EROFS => Some(Self::ReadOnly),
            libc::EACCES | libc::EPERM => Some(Self::Denied),
            _ => None,
        })
    }

    /// What the user can do about it.
    pub fn advice(self) -> &'static str {
        match self {
            Self::Full => "the disk (or quota) is full: free some room, then run the same command again",
            Self::ReadOnly => "the folder is on a read-only filesystem: choose another --out",
            Self::Denied => "you may not write there: fix the folder's permissions, or choose another --out",
        }
    }
}
