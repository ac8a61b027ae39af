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
/// count), into `out`. A task × method × seed found in two of them is taken once when both are
/// the same run (the same recorded weights and evaluation figures: a filter sweep retrains the
/// table's Vanilla cells bitwise); otherwise it is an error.
pub fn write_from(dirs: &[PathBuf], out: &Path, exclude: &[String], convention: Convention) -> Result<Report> {
    let (mut cells, mut missing) = (Vec::new(), Vec::<String>::new());
    for dir in dirs {
        let (found, m) = report::collect(dir)?;
        missing.extend(m);
        for c in found {
            let Some(first) = cells.iter().find(|f: &&report::CellResult| {
                (f.task.as_str(), f.method.as_str(), f.seed) == (c.task.as_str(), c.method.as_str(), c.seed)
            }) else {
                cells.push(c);
                continue;
            };
            let weights = |d: &Path| crate::manifest::recorded_hash(d, crate::run::MODEL);
            let same_run = weights(&first.dir).is_some()
                && weights(&first.dir) == weights(&c.dir)
                && (first.eval.return_mean, first.eval.sm_mean) == (c.eval.return_mean, c.eval.sm_mean);
            if !same_run {
                bail!(
                    "{}/{}/s{} is in more than one of the sweep directories ({} and {}) with other results; \
                     give each cell once",
                    c.task,
                    c.method,
                    c.seed,
                    first.dir.display(),
                    c.dir.display()
                );
            }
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
