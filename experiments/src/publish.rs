//! A report's files: `report.md`, `results.csv`, `results.json` and the figures, from the
//! finished cells of one or more sweep directories. Apart from `report.rs` (the tables) and
//! `plots.rs` (the figures) so that neither depends on the other's output.

use crate::plots;
use crate::report::{self, Report};
use crate::run;
use crate::smoothness::Convention;
use anyhow::{Context, Result, bail};
use std::path::{Path, PathBuf};

/// Read `dir`, write report.md, results.csv, results.json and the figures (plots/, PNG and
/// SVG) there, and return the report. A figure that cannot be drawn is a warning: the tables
/// are written first and stay.
pub fn write(dir: &Path, exclude: &[String], convention: Convention) -> Result<Report> {
    write_from(&[dir.to_path_buf()], dir, exclude, convention)
}

/// [`write`] over the cells of several sweep directories (e.g. one sweep per budget or seed
/// count), into `out`. A task × method × seed found in two of them is an error.
pub fn write_from(dirs: &[PathBuf], out: &Path, exclude: &[String], convention: Convention) -> Result<Report> {
    let (mut cells, mut missing) = (Vec::new(), Vec::new());
    for dir in dirs {
        let (c, m) = report::collect(dir)?;
        cells.extend(c);
        missing.extend(m);
    }
    let mut seen = std::collections::BTreeSet::new();
    for c in &cells {
        if !seen.insert((c.task.clone(), c.method.clone(), c.seed)) {
            bail!(
                "{}/{}/s{} is in more than one of the sweep directories; give each cell once",
                c.task,
                c.method,
                c.seed
            );
        }
    }
    if cells.is_empty() {
        let listed = if missing.is_empty() { String::new() } else { format!(" ({})", missing.join(", ")) };
        bail!(
            "{} has no finished cells yet{listed}",
            dirs.iter().map(|d| d.display().to_string()).collect::<Vec<_>>().join(", ")
        );
    }
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    let report = report::build(&cells, missing, exclude, convention);
    run::write_atomic(&out.join("report.md"), report.markdown().as_bytes())?;
    run::write_atomic(&out.join("results.csv"), report.csv().as_bytes())?;
    run::write_atomic(&out.join("results.json"), serde_json::to_string_pretty(&report)?.as_bytes())?;
    if let Err(e) = plots::write_all(out, &report, &cells) {
        eprintln!("warning: figures not drawn: {e:#}");
    }
    Ok(report)
}
