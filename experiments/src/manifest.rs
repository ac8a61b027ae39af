//! `manifest.json`: the sha256 of every file a run (or a sweep cell, or a checkpoint) wrote,
//! recorded after the files are in place and read back before they are trusted, as restic and
//! git hash their content and SQLite checks each page it reads. A file that does not match is
//! an error that names it, never a number; a folder from before manifests is read as it is and
//! called unverified, never damaged.

use crate::digest::sha256_hex;
use crate::files;
use anyhow::{Context, Result, bail};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;

pub const MANIFEST: &str = "manifest.json";

/// The files a results folder in git leaves out (the weights, the raw metrics, the DR draws;
/// `scripts/commit-cells.sh` keeps `metrics.csv.gz`): their absence is not damage.
const MAY_BE_LEFT_OUT: &[&str] = &[files::MODEL, files::METRICS, files::DRAWS];

#[derive(Debug, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct Manifest {
    /// File name (in the folder) → sha256 of its bytes.
    files: BTreeMap<String, String>,
}

/// The folder's manifest; `None` for a folder from before manifests. One that does not parse is
/// an error naming it.
fn read(dir: &Path) -> Result<Option<Manifest>> {
    let path = dir.join(MANIFEST);
    let text = match std::fs::read_to_string(&path) {
        Ok(text) => text,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(e).with_context(|| format!("cannot read {}", path.display())),
    };
    serde_json::from_str(&text).map(Some).map_err(|e| {
        anyhow::anyhow!(
            "{} does not parse ({e}): the folder's record of its files is damaged, so none of them can be trusted",
            path.display()
        )
    })
}

/// Record the sha256 of `names` (files in `dir`) in its manifest, keeping the entries of other
/// files; written atomically, after the files.
pub fn record(dir: &Path, names: &[&str]) -> Result<()> {
    let mut manifest = read(dir)?.unwrap_or_default();
    for name in names {
        let path = dir.join(name);
        let bytes = std::fs::read(&path).with_context(|| format!("cannot read {} to record it", path.display()))?;
        manifest.files.insert(name.to_string(), sha256_hex(&bytes));
    }
    files::write_atomic(&dir.join(MANIFEST), serde_json::to_string_pretty(&manifest)?.as_bytes())
}

/// The sha256 recorded for `name` in `dir`: its manifest's entry, or for the weights of a run
/// from before manifests, `model.sha256`'s.
pub fn recorded_hash(dir: &Path, name: &str) -> Option<String> {
    if let Some(hash) = read(dir).ok().flatten().and_then(|m| m.files.get(name).cloned()) {
        return Some(hash);
    }
    let line = (name == files::MODEL).then(|| std::fs::read_to_string(dir.join(files::MODEL_SHA256)).ok())??;
    line.split_whitespace().next().map(str::to_string)
}

/// [`record`] in a folder that has a manifest; one from before manifests is left without.
pub fn add(dir: &Path, names: &[&str]) -> Result<()> {
    if dir.join(MANIFEST).exists() { record(dir, names) } else { Ok(()) }
}

/// `dir/name`'s bytes, checked against the folder's manifest when it lists the file.
pub fn read_verified(dir: &Path, name: &str) -> Result<Vec<u8>> {
    let manifest = read(dir)?;
    let path = dir.join(name);
    let bytes = std::fs::read(&path).with_context(|| format!("cannot read {}", path.display()))?;
    check_listed_hash(dir, manifest.as_ref(), name, &bytes, &path)?;
    Ok(bytes)
}

/// `bytes` (read from `shown`) against the sha256 `manifest` lists for `name`, if it lists one.
fn check_listed_hash(dir: &Path, manifest: Option<&Manifest>, name: &str, bytes: &[u8], shown: &Path) -> Result<()> {
    if let Some(want) = manifest.and_then(|m| m.files.get(name))
        && sha256_hex(bytes) != *want
    {
        bail!(
            "{} does not match the sha256 of {name} in {}: the file is damaged. {}",
            shown.display(),
            dir.join(MANIFEST).display(),
            REMEDY
        );
    }
    Ok(())
}

/// [`read_verified`] as text.
pub fn read_verified_text(dir: &Path, name: &str) -> Result<String> {
    String::from_utf8(read_verified(dir, name)?).with_context(|| format!("{} is not text", dir.join(name).display()))
}

/// [`read_verified_text`], or where a results folder in git keeps only `name.gz` (the metrics,
/// see [`MAY_BE_LEFT_OUT`]), its decompressed content, checked against `name`'s entry.
pub fn read_verified_text_or_gzipped(dir: &Path, name: &str) -> Result<String> {
    if dir.join(name).exists() || !MAY_BE_LEFT_OUT.contains(&name) {
        return read_verified_text(dir, name);
    }
    let gz = dir.join(format!("{name}.gz"));
    let file = std::fs::File::open(&gz).with_context(|| format!("cannot read {} or {}", name, gz.display()))?;
    let mut bytes = Vec::new();
    std::io::Read::read_to_end(&mut flate2::read::GzDecoder::new(file), &mut bytes)
        .with_context(|| format!("{} does not decompress", gz.display()))?;
    check_listed_hash(dir, read(dir)?.as_ref(), name, &bytes, &gz)?;
    String::from_utf8(bytes).with_context(|| format!("{} is not text", gz.display()))
}

/// Whether the manifest of `dir` lists `name`.
pub fn lists(dir: &Path, name: &str) -> Result<bool> {
    Ok(read(dir)?.is_some_and(|m| m.files.contains_key(name)))
}

const REMEDY: &str = "Train the run again (in a sweep, run the same bench command: it re-runs damaged cells)";

/// What [`check`] finds in a folder.
#[derive(Debug, Clone, PartialEq)]
pub enum Status {
    /// Every file the manifest lists is there (or may be left out) and matches.
    Verified,
    /// No manifest: written before manifests, read as it is.
    Unverified,
    /// The files that are damaged or missing, each with why.
    Damaged(Vec<(String, String)>),
}

/// Why a required file counts as damaged when the manifest does not list it yet.
const NOT_RECORDED: &str = "not recorded in the manifest (the run did not finish writing it)";

impl Status {
    /// Damaged only in files the run has not recorded yet: a run still going, or killed.
    pub fn is_unfinished(&self) -> bool {
        matches!(self, Self::Damaged(files) if files.iter().all(|(_, why)| why == NOT_RECORDED))
    }

    /// The damaged files, comma-separated with their reasons, for logs and reports.
    pub fn describe(&self) -> String {
        match self {
            Self::Verified => "verified".into(),
            Self::Unverified => "unverified (written before manifests)".into(),
            Self::Damaged(files) => files.iter().map(|(f, why)| format!("{f}: {why}")).collect::<Vec<_>>().join("; "),
        }
    }
}

/// Check every file the manifest of `dir` lists, and that it lists each of `required`.
pub fn check(dir: &Path, required: &[&str]) -> Status {
    let manifest = match read(dir) {
        Ok(Some(m)) => m,
        Ok(None) => return Status::Unverified,
        Err(e) => return Status::Damaged(vec![(MANIFEST.into(), format!("{e:#}"))]),
    };
    let mut damaged = Vec::new();
    for name in required {
        if !manifest.files.contains_key(*name) {
            damaged.push((name.to_string(), NOT_RECORDED.into()));
        }
    }
    for (name, want) in &manifest.files {
        let path = dir.join(name);
        let got = match std::fs::read(&path) {
            Ok(bytes) => sha256_hex(&bytes),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => match left_out(dir, name) {
                LeftOut::Allowed => continue,
                LeftOut::Gzipped(Ok(hash)) => hash,
                LeftOut::Gzipped(Err(why)) => {
                    damaged.push((format!("{name}.gz"), why));
                    continue;
                }
                LeftOut::Missing => {
                    damaged.push((name.clone(), "missing".into()));
                    continue;
                }
            },
            Err(e) => {
                damaged.push((name.clone(), format!("cannot be read ({e})")));
                continue;
            }
        };
        if got != *want {
            damaged
                .push((name.clone(), format!("its sha256 does not match {MANIFEST} (the file or {MANIFEST} changed)")));
        }
    }
    if damaged.is_empty() { Status::Verified } else { Status::Damaged(damaged) }
}

enum LeftOut {
    Allowed,
    /// Kept gzipped beside: the hash of its content, or why it cannot be read.
    Gzipped(std::result::Result<String, String>),
    Missing,
}

fn left_out(dir: &Path, name: &str) -> LeftOut {
    if !MAY_BE_LEFT_OUT.contains(&name) {
        return LeftOut::Missing;
    }
    let gz = dir.join(format!("{name}.gz"));
    let Ok(file) = std::fs::File::open(&gz) else { return LeftOut::Allowed };
    let mut bytes = Vec::new();
    match std::io::Read::read_to_end(&mut flate2::read::GzDecoder::new(file), &mut bytes) {
        Ok(_) => LeftOut::Gzipped(Ok(sha256_hex(&bytes))),
        Err(e) => LeftOut::Gzipped(Err(format!("does not decompress ({e})"))),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_recorded_folder_verifies_and_each_kind_of_damage_is_named() {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        std::fs::write(d.join(files::CONFIG), "seed = 1\n").unwrap();
        std::fs::write(d.join(files::EVAL), "{}").unwrap();
        std::fs::write(d.join(files::METRICS), "iteration\n1\n").unwrap();
        assert_eq!(check(d, &[files::EVAL]), Status::Unverified);
        record(d, &[files::CONFIG, files::EVAL, files::METRICS]).unwrap();
        assert_eq!(check(d, &[files::EVAL]), Status::Verified);
        assert_eq!(read_verified_text(d, files::CONFIG).unwrap(), "seed = 1\n");

        // The raw metrics may be left out, or kept gzipped if the content matches.
        std::fs::remove_file(d.join(files::METRICS)).unwrap();
        assert_eq!(check(d, &[]), Status::Verified);
        let gz = |text: &[u8]| {
            let mut e = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::default());
            std::io::Write::write_all(&mut e, text).unwrap();
            e.finish().unwrap()
        };
        std::fs::write(d.join("metrics.csv.gz"), gz(b"iteration\n1\n")).unwrap();
        assert_eq!(check(d, &[]), Status::Verified);
        assert_eq!(read_verified_text_or_gzipped(d, files::METRICS).unwrap(), "iteration\n1\n");
        std::fs::write(d.join("metrics.csv.gz"), gz(b"iteration\n2\n")).unwrap();
        assert!(matches!(&check(d, &[]), Status::Damaged(f) if f[0].0 == "metrics.csv"));
        let err = read_verified_text_or_gzipped(d, files::METRICS).unwrap_err().to_string();
        assert!(err.contains("metrics.csv.gz does not match the sha256 of metrics.csv"), "{err}");
        std::fs::write(d.join("metrics.csv.gz"), b"garbage").unwrap();
        assert!(matches!(&check(d, &[]), Status::Damaged(f) if f[0].0 == "metrics.csv.gz"));
        assert!(format!("{:#}", read_verified_text_or_gzipped(d, files::METRICS).unwrap_err()).contains("decompress"));
        std::fs::remove_file(d.join("metrics.csv.gz")).unwrap();
        assert!(read_verified_text_or_gzipped(d, files::METRICS).unwrap_err().to_string().contains("cannot read"));

        // One flipped byte, a deleted evaluation, a required file never recorded.
        std::fs::write(d.join(files::CONFIG), "seed = 2\n").unwrap();
        let err = read_verified(d, files::CONFIG).unwrap_err().to_string();
        assert!(err.contains("config.toml does not match") && err.contains("damaged"), "{err}");
        std::fs::remove_file(d.join(files::EVAL)).unwrap();
        let Status::Damaged(files) = check(d, &[files::DEPLOY]) else { panic!("damaged") };
        let names: Vec<&str> = files.iter().map(|(f, _)| f.as_str()).collect();
        assert_eq!(names, [files::DEPLOY, files::CONFIG, files::EVAL], "{files:?}");

        // A damaged manifest is itself named, and trusts nothing.
        std::fs::write(d.join(MANIFEST), "{\"files\": {").unwrap();
        assert!(matches!(&check(d, &[]), Status::Damaged(f) if f[0].0 == MANIFEST));
        assert!(read_verified(d, files::CONFIG).unwrap_err().to_string().contains("manifest.json does not parse"));
    }
}
