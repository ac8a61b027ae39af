//! `workbench report DIR`: the paper's results table from a sweep directory.
//!
//! Per task, each method's return and Sm (each seed's evaluation mean, then mean ± sd over
//! seeds, population sd as numpy's default) with bootstrap 95 % confidence intervals of the
//! mean; the best value bold. Headline figures as the paper states them: mean % smoothness
//! improvement over Vanilla and worst-case % return degradation, over the tasks not excluded.
//! Sm is on the paper's scale unless the caps convention is asked for; where the paper has a
//! cell for the task and method, its mean ± sd stands beside ours, with the gap in the paper's
//! sd and both Sm ratios to Vanilla.

use crate::bench::split_variant;
use crate::deploy::DeploySummary;
use crate::eval::{EvalSummary, mean_std};
use crate::paper::{self, PaperCell};
use crate::run;
use crate::smoothness::Convention;
use anyhow::{Context, Result, bail};
use rand::{Rng, SeedableRng};
use serde::Serialize;
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Mean, sd and a bootstrap 95 % interval of the mean, over seeds.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Stat {
    pub mean: f64,
    pub sd: f64,
    pub ci_low: f64,
    pub ci_high: f64,
    pub n: usize,
}

impl Stat {
    /// `resamples` bootstrap means drawn with a fixed seed, so a report is reproducible.
    pub fn of(values: &[f64], resamples: usize) -> Self {
        let (mean, sd) = mean_std(values);
        let n = values.len();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0x5eed);
        let mut means: Vec<f64> =
            (0..resamples).map(|_| (0..n).map(|_| values[rng.random_range(0..n)]).sum::<f64>() / n as f64).collect();
        means.sort_by(f64::total_cmp);
        let pick = |q: f64| means[((q * (resamples - 1) as f64).round() as usize).min(resamples - 1)];
        Self { mean, sd, ci_low: pick(0.025), ci_high: pick(0.975), n }
    }
}

/// One task × method row.
#[derive(Debug, Clone, Serialize)]
pub struct Row {
    pub task: String,
    pub method: String,
    pub seeds: Vec<u64>,
    #[serde(rename = "return")]
    pub ret: Stat,
    pub sm: Stat,
    /// Our Sm over our Vanilla's on the same task.
    pub sm_ratio: Option<f64>,
    /// The paper's cell (only for the paper convention, whose scale it is on).
    pub paper: Option<PaperCell>,
    /// The paper's Sm over its Vanilla's.
    pub paper_sm_ratio: Option<f64>,
    /// Return and Sm under `deploy` (held-out dynamics), over the seeds that have it, and the
    /// same seeds and length on the training dynamics.
    pub deploy_ret: Option<Stat>,
    pub deploy_sm: Option<Stat>,
    pub nominal_ret: Option<Stat>,
    pub nominal_sm: Option<Stat>,
    /// The task's own metrics (falls, tracking errors, ...) as `(sim, deploy)` over the deployed
    /// seeds, for each metric that every one of them reports on both dynamics.
    pub deploy_metrics: BTreeMap<String, (Stat, Stat)>,
    /// Environment steps per second and wall minutes of training, over the seeds whose metrics
    /// say so (rows evaluated through a filter reuse their base cells' training and have none).
    pub steps_per_s: Option<Stat>,
    pub train_minutes: Option<Stat>,
}

impl Row {
    /// (ours − paper) / paper's sd, for the return and the Sm ratio to Vanilla (the ratio's
    /// spread taken as the paper's relative Sm sd): how far ours lies from theirs.
    pub fn gaps(&self) -> Option<(f64, f64)> {
        let p = self.paper?;
        let ret = (self.ret.mean - p.return_mean) / p.return_sd;
        let ratio = match (self.sm_ratio, self.paper_sm_ratio) {
            (Some(ours), Some(theirs)) if p.sm_sd > 0.0 => (ours - theirs) / (theirs * p.sm_sd / p.sm_mean),
            _ => f64::NAN,
        };
        Some((ret, ratio))
    }
}

/// The paper's headline figures for one method against Vanilla.
#[derive(Debug, Clone, Serialize)]
pub struct Headline {
    pub method: String,
    /// Mean over the included tasks of (Sm_vanilla − Sm) / Sm_vanilla · 100.
    pub smoothness_improvement_pct: f64,
    /// Max over the included tasks of (R_vanilla − R) / |R_vanilla| · 100 (positive = worse).
    pub worst_return_degradation_pct: f64,
    pub worst_task: String,
}

#[derive(Debug, Clone, Serialize)]
pub struct Report {
    /// The Sm convention of every Sm in the report.
    pub sm_convention: Convention,
    pub rows: Vec<Row>,
    pub headlines: Vec<Headline>,
    /// Per task with a grid: each method's Pareto front and the front over all methods.
    pub fronts: Vec<crate::pareto::Front>,
    pub excluded_tasks: Vec<String>,
    /// Cells found without results (unfinished or failed).
    pub missing_cells: Vec<String>,
    /// The rows whose actions pass through a low-pass filter.
    pub filters: Vec<FilterRow>,
}

/// A report row whose cells ran with `task.action_filter`.
#[derive(Debug, Clone, Serialize)]
pub struct FilterRow {
    pub task: String,
    pub method: String,
    pub filter: String,
    /// In the training loop too (`+trained-`), or at evaluation and deployment only.
    pub trained: bool,
    /// The filter's group delay at 0 Hz at the task's control rate.
    pub group_delay_ms: f64,
}

/// The filter rows among `cells`, one per task and row, from their configs.
fn filter_rows(cells: &[CellResult]) -> Vec<FilterRow> {
    let mut rows: Vec<FilterRow> = Vec::new();
    let mut control_dt = std::collections::BTreeMap::new();
    for c in cells {
        if rows.iter().any(|r| r.task == c.task && r.method == c.method) {
            continue;
        }
        let Ok(text) = crate::manifest::read_verified_text(&c.dir, run::CONFIG) else { continue };
        let Ok(cfg) = crate::TrainConfig::from_toml(&text, run::CONFIG) else { continue };
        let Some(value) = cfg.task.options.get(tasks::action_filter::OPTION) else { continue };
        let Ok(spec) = value.clone().try_into::<tasks::action_filter::FilterSpec>() else { continue };
        // A task is built once for its control period (a MuJoCo task loads its model).
        let dt =
            *control_dt.entry(c.task.clone()).or_insert_with(|| tasks::make(&c.task).map(|t| t.spec().control_dt).ok());
        let Some(dt) = dt else { continue };
        let Ok(delay) = spec.group_delay_s(dt) else { continue };
        rows.push(FilterRow {
            task: c.task.clone(),
            method: c.method.clone(),
            filter: spec.label(),
            trained: c.method.contains("+trained-"),
            group_delay_ms: delay * 1e3,
        });
    }
    rows
}

/// What training a cell took, from its metrics.
#[derive(Debug, Clone, Copy, Serialize, PartialEq)]
pub struct TrainingCost {
    /// Environment steps at the last iteration.
    pub steps: f64,
    /// The iterations' wall time: each one's steps over its steps per second.
    pub seconds: f64,
}

/// The named columns of a cell's `metrics.csv` (or the `metrics.csv.gz` git keeps), per
/// iteration; a row lacking a finite value in one of them is skipped, and where a resumed run
/// wrote an iteration twice the last row wins.
pub(crate) fn metric_columns(dir: &Path, names: &[&str]) -> Result<BTreeMap<i64, Vec<f64>>> {
    let text = crate::manifest::read_verified_text_or_gzipped(dir, run::METRICS)?;
    let path = dir.join(run::METRICS);
    let mut lines = text.lines().filter(|l| !l.trim().is_empty());
    let header: Vec<&str> = lines.next().unwrap_or_default().split(',').map(str::trim).collect();
    let column = |name: &str| {
        header.iter().position(|h| *h == name).with_context(|| format!("{}: the header lacks {name}", path.display()))
    };
    let iteration = column("iteration")?;
    let wanted: Vec<usize> = names.iter().map(|n| column(n)).collect::<Result<_>>()?;
    let mut rows = BTreeMap::new();
    for line in lines {
        let cells: Vec<&str> = line.split(',').collect();
        let value = |j: usize| cells.get(j).and_then(|c| c.trim().parse::<f64>().ok()).filter(|v| v.is_finite());
        let values: Option<Vec<f64>> = wanted.iter().map(|&j| value(j)).collect();
        if let (Some(i), Some(values)) = (value(iteration), values) {
            rows.insert(i as i64, values);
        }
    }
    Ok(rows)
}

/// A cell's [`TrainingCost`], or `None` where its metrics lack the columns (or the file).
pub fn training_cost(dir: &Path) -> Option<TrainingCost> {
    let rows = metric_columns(dir, &["timesteps", "fps"]).ok()?;
    let (mut steps, mut seconds) = (0.0, 0.0);
    for v in rows.values() {
        let (timesteps, fps) = (v[0], v[1]);
        if fps > 0.0 {
            seconds += (timesteps - steps) / fps;
        }
        steps = timesteps;
    }
    (seconds > 0.0).then_some(TrainingCost { steps, seconds })
}

/// A finished cell read back.
pub struct CellResult {
    pub task: String,
    pub method: String,
    pub seed: u64,
    pub dir: PathBuf,
    pub eval: EvalSummary,
    /// `workbench deploy`'s summary, where the cell has one (`deploy.json`).
    pub deploy: Option<DeploySummary>,
    /// From its metrics, where they have the columns.
    pub cost: Option<TrainingCost>,
}

/// Every finished cell under `dir/cells/<task>/<method>/s<seed>`.
pub fn collect(dir: &Path) -> Result<(Vec<CellResult>, Vec<String>)> {
    let cells = dir.join("cells");
    if !cells.is_dir() {
        bail!("{} is not a sweep directory (no cells/); run `workbench bench` first", dir.display());
    }
    let mut found = Vec::new();
    let mut missing = Vec::new();
    let subdirs = |p: &Path| -> Result<Vec<PathBuf>> {
        let mut v: Vec<PathBuf> =
            std::fs::read_dir(p)?.filter_map(|e| e.ok()).map(|e| e.path()).filter(|p| p.is_dir()).collect();
        v.sort();
        Ok(v)
    };
    for task_dir in subdirs(&cells)? {
        for method_dir in subdirs(&task_dir)? {
            // Cells whose last run failed (and that have not finished since), with why.
            for entry in std::fs::read_dir(&method_dir)?.filter_map(|e| e.ok()) {
                let name = entry.file_name().to_string_lossy().into_owned();
                let Some(cell) = name.strip_suffix(".failed") else { continue };
                if !crate::bench::is_complete(&method_dir.join(cell)) || !method_dir.join(cell).exists() {
                    let why = std::fs::read_to_string(entry.path()).unwrap_or_default();
                    let why = why.lines().next().unwrap_or("no reason recorded");
                    missing.push(format!("{}/{}/{cell} (failed: {why})", file_name(&task_dir), file_name(&method_dir)));
                }
            }
            for cell_dir in subdirs(&method_dir)? {
                let name = cell_dir.file_name().and_then(|n| n.to_str()).unwrap_or_default().to_string();
                let Some(seed) = name.strip_prefix('s').and_then(|s| s.parse::<u64>().ok()) else { continue };
                let label = format!("{}/{}/{name}", file_name(&task_dir), file_name(&method_dir));
                let status = crate::bench::cell_status(&cell_dir);
                if let crate::manifest::Status::Damaged(_) = status {
                    // Never a number from a damaged file: the cell is listed, with why.
                    missing.push(match status.is_unfinished() {
                        true => label,
                        false => format!("{label} (damaged: {})", status.describe()),
                    });
                    continue;
                }
                let eval: EvalSummary =
                    read_result(&cell_dir, run::EVAL)?.with_context(|| format!("{label}: eval.json is missing"))?;
                let deploy = read_result(&cell_dir, run::DEPLOY)?;
                let cost = training_cost(&cell_dir);
                found.push(CellResult {
                    task: file_name(&task_dir),
                    method: file_name(&method_dir),
                    seed,
                    dir: cell_dir,
                    eval,
                    deploy,
                    cost,
                });
            }
        }
    }
    Ok((found, missing))
}

/// A cell's result file, checked against its manifest; `None` if it is not there.
fn read_result<T: serde::de::DeserializeOwned>(cell_dir: &Path, name: &str) -> Result<Option<T>> {
    if !cell_dir.join(name).exists() {
        return Ok(None);
    }
    let text = crate::manifest::read_verified_text(cell_dir, name)?;
    serde_json::from_str(&text).map(Some).with_context(|| format!("cannot parse {}", cell_dir.join(name).display()))
}

fn file_name(p: &Path) -> String {
    p.file_name().and_then(|n| n.to_str()).unwrap_or_default().to_string()
}

/// Build the report from finished cells.
pub fn build(cells: &[CellResult], missing: Vec<String>, exclude: &[String], convention: Convention) -> Report {
    let mut groups: BTreeMap<(String, String), Vec<&CellResult>> = BTreeMap::new();
    for c in cells {
        groups.entry((c.task.clone(), c.method.clone())).or_default().push(c);
    }
    let order = |m: &str| {
        let base = split_variant(m).0;
        crate::bench::PAPER_METHODS.iter().position(|p| *p == base).unwrap_or(usize::MAX)
    };
    let mut rows: Vec<Row> = groups
        .into_iter()
        .map(|((task, method), cs)| {
            let deployed: Vec<&DeploySummary> = cs.iter().filter_map(|c| c.deploy.as_ref()).collect();
            let deploy_stat = |f: &dyn Fn(&DeploySummary) -> f64| {
                (!deployed.is_empty()).then(|| Stat::of(&deployed.iter().map(|d| f(d)).collect::<Vec<_>>(), 2000))
            };
            let deploy_metrics = deployed
                .first()
                .map(|d| d.held_out.task_metrics.keys())
                .into_iter()
                .flatten()
                .filter_map(|key| {
                    let values: Option<Vec<(f64, f64)>> = deployed
                        .iter()
                        .map(|d| Some((*d.nominal.task_metrics.get(key)?, *d.held_out.task_metrics.get(key)?)))
                        .collect();
                    let (sim, deploy): (Vec<f64>, Vec<f64>) = values?.into_iter().unzip();
                    Some((key.clone(), (Stat::of(&sim, 2000), Stat::of(&deploy, 2000))))
                })
                .collect();
            let costs: Vec<TrainingCost> = cs.iter().filter_map(|c| c.cost).collect();
            let cost_stat = |f: &dyn Fn(&TrainingCost) -> f64| {
                (!costs.is_empty()).then(|| Stat::of(&costs.iter().map(f).collect::<Vec<_>>(), 2000))
            };
            Row {
                deploy_metrics,
                steps_per_s: cost_stat(&|c| c.steps / c.seconds),
                train_minutes: cost_stat(&|c| c.seconds / 60.0),
                deploy_ret: deploy_stat(&|d| d.held_out.return_mean),
                deploy_sm: deploy_stat(&|d| d.held_out.sm(convention).0),
                nominal_ret: deploy_stat(&|d| d.nominal.return_mean),
                nominal_sm: deploy_stat(&|d| d.nominal.sm(convention).0),
                seeds: cs.iter().map(|c| c.seed).collect(),
                ret: Stat::of(&cs.iter().map(|c| c.eval.return_mean).collect::<Vec<_>>(), 2000),
                sm: Stat::of(&cs.iter().map(|c| c.eval.sm(convention).0).collect::<Vec<_>>(), 2000),
                paper: if convention == Convention::Paper { paper::cell(&task, &method) } else { None },
                task,
                method,
                sm_ratio: None,
                paper_sm_ratio: None,
            }
        })
        .collect();
    // Each row's Vanilla Sm, ours and the paper's.
    let baselines: Vec<Option<(f64, Option<f64>)>> = rows
        .iter()
        .map(|r| vanilla_row(&rows, &r.task, &r.method).map(|i| (rows[i].sm.mean, rows[i].paper.map(|p| p.sm_mean))))
        .collect();
    for (r, baseline) in rows.iter_mut().zip(baselines) {
        if let Some((ours, theirs)) = baseline {
            r.sm_ratio = Some(r.sm.mean / ours);
            r.paper_sm_ratio = theirs.zip(r.paper).map(|(v, p)| p.sm_mean / v);
        }
    }
    rows.sort_by(|a, b| {
        a.task
            .cmp(&b.task)
            .then(order(&a.method).cmp(&order(&b.method)))
            .then(split_variant(&a.method).0.cmp(split_variant(&b.method).0))
            .then(by_point(&a.method, &b.method))
    });

    let included: Vec<&str> = {
        let mut t: Vec<&str> =
            rows.iter().map(|r| r.task.as_str()).filter(|t| !exclude.iter().any(|e| e == t)).collect();
        t.dedup();
        t
    };
    let find = |task: &str, method: &str| rows.iter().find(|r| r.task == task && r.method == method);
    let mut methods: Vec<String> =
        rows.iter().map(|r| r.method.clone()).filter(|m| split_variant(m).0 != "vanilla").collect();
    methods
        .sort_by(|a, b| order(a).cmp(&order(b)).then(split_variant(a).0.cmp(split_variant(b).0)).then(by_point(a, b)));
    methods.dedup();
    let headlines = methods
        .into_iter()
        .filter_map(|m| {
            let mut improvements = Vec::new();
            let mut worst = (f64::NEG_INFINITY, String::new());
            for task in &included {
                let Some(r) = find(task, &m) else { continue };
                let Some(v) = vanilla_row(&rows, task, &m).map(|i| &rows[i]) else { continue };
                improvements.push((v.sm.mean - r.sm.mean) / v.sm.mean * 100.0);
                let degradation = (v.ret.mean - r.ret.mean) / v.ret.mean.abs() * 100.0;
                if degradation > worst.0 {
                    worst = (degradation, task.to_string());
                }
            }
            (!improvements.is_empty()).then(|| Headline {
                method: m,
                smoothness_improvement_pct: improvements.iter().sum::<f64>() / improvements.len() as f64,
                worst_return_degradation_pct: worst.0,
                worst_task: worst.1,
            })
        })
        .collect();
    let fronts = crate::pareto::fronts(rows.iter().map(|r| {
        (r.task.as_str(), crate::pareto::FrontPoint::of_row(&r.method, (r.ret.mean, r.ret.sd), (r.sm.mean, r.sm.sd)))
    }));
    Report {
        sm_convention: convention,
        rows,
        headlines,
        fronts,
        excluded_tasks: exclude.to_vec(),
        missing_cells: missing,
        filters: filter_rows(cells),
    }
}

/// The index of the Vanilla row that `method`'s row on `task` is measured against: Vanilla at
/// the most of `method`'s grid values that Vanilla has too. A sweep over `ppo.ent_coef` has a
/// `vanilla@ppo.ent_coef=…` per value; one over `params.caps.lambda_t` has plain `vanilla`.
fn vanilla_row(rows: &[Row], task: &str, method: &str) -> Option<usize> {
    let point = split_variant(method).1;
    rows.iter()
        .enumerate()
        .filter(|(_, r)| r.task == task)
        .filter_map(|(i, r)| {
            let (base, theirs) = split_variant(&r.method);
            (base == "vanilla" && theirs.iter().all(|kv| point.contains(kv))).then_some((theirs.len(), i))
        })
        .max_by_key(|&(shared, i)| (shared, std::cmp::Reverse(i)))
        .map(|(_, i)| i)
}

/// A CSV field, quoted when it holds a comma or a quote (a grid point of several axes).
fn csv_field(text: &str) -> String {
    if text.contains([',', '"']) { format!("\"{}\"", text.replace('"', "\"\"")) } else { text.to_string() }
}

/// Grid points of one method in numeric order of their values (`0.03` before `0.1` before
/// `10`), text order where a value is not a number.
fn by_point(a: &str, b: &str) -> std::cmp::Ordering {
    let (pa, pb) = (split_variant(a).1, split_variant(b).1);
    for ((ka, va), (kb, vb)) in pa.iter().zip(&pb) {
        let by_value = match (va.parse::<f64>(), vb.parse::<f64>()) {
            (Ok(x), Ok(y)) => x.total_cmp(&y),
            _ => va.cmp(vb),
        };
        let o = ka.cmp(kb).then(by_value);
        if o.is_ne() {
            return o;
        }
    }
    pa.len().cmp(&pb.len())
}

fn cell(s: &Stat, digits: usize, bold: bool) -> String {
    let text = format!("{:.d$} ± {:.d$} [{:.d$}, {:.d$}]", s.mean, s.sd, s.ci_low, s.ci_high, d = digits);
    if bold { format!("**{text}**") } else { text }
}

/// Digits that show a value's leading significant figures.
fn digits_for(values: impl Iterator<Item = f64>) -> usize {
    let max = values.map(f64::abs).filter(|v| v.is_finite()).fold(0.0, f64::max);
    if max == 0.0 { 3 } else { (3 - max.log10().floor() as i64).clamp(0, 8) as usize }
}

impl Report {
    /// Per task with deployments: each method's return and Sm under `eval` and under `deploy`
    /// (held-out dynamics), and how much rougher its actions get there.
    fn deployment_markdown(&self) -> String {
        let mut md = String::new();
        let mut tasks: Vec<&str> =
            self.rows.iter().filter(|r| r.deploy_sm.is_some()).map(|r| r.task.as_str()).collect();
        tasks.dedup();
        for task in tasks {
            let rows: Vec<&Row> = self.rows.iter().filter(|r| r.task == task && r.deploy_sm.is_some()).collect();
            let (dr, ds) =
                (digits_for(rows.iter().map(|r| r.ret.mean)), digits_for(rows.iter().map(|r| r.sm.mean)) + 1);
            let _ = write!(
                md,
                "\n## {task}: deployment on held-out dynamics\n\n`workbench deploy` (latency, motor speed limit, stronger sensor noise, friction and mass beyond training, a push), against the same seeds and trajectory length on the training dynamics (*sim*): Sm on the paper's scale grows with length, so a deployment (6 s on the Go1, one 10 s episode on the hand) is compared only with the same length. Mean ± sd over the seeds deployed.\n\n| method | seeds | sim return | deploy return | sim Sm | deploy Sm | deploy Sm / sim Sm |\n|---|---|---|---|---|---|---|\n"
            );
            for r in &rows {
                let (Some(dret), Some(dsm), Some(nret), Some(nsm)) =
                    (&r.deploy_ret, &r.deploy_sm, &r.nominal_ret, &r.nominal_sm)
                else {
                    continue;
                };
                let pm = |s: &Stat, d: usize| format!("{:.d$} ± {:.d$}", s.mean, s.sd);
                let _ = writeln!(
                    md,
                    "| {} | {} | {} | {} | {} | {} | {:.2} |",
                    r.method,
                    dsm.n,
                    pm(nret, dr),
                    pm(dret, dr),
                    pm(nsm, ds),
                    pm(dsm, ds),
                    dsm.mean / nsm.mean
                );
            }
            md += &Self::deploy_metrics_markdown(&rows);
        }
        md
    }

    /// The task's own metrics of deployed rows, as sim → deploy.
    fn deploy_metrics_markdown(rows: &[&Row]) -> String {
        let mut keys: Vec<&String> = rows.iter().flat_map(|r| r.deploy_metrics.keys()).collect();
        keys.sort();
        keys.dedup();
        if keys.is_empty() {
            return String::new();
        }
        let mut md =
            String::from("\nThe task's own metrics, sim → deploy (mean over the seeds deployed):\n\n| method |");
        for k in &keys {
            let _ = write!(md, " {k} |");
        }
        md += "\n|---|";
        md += &"---|".repeat(keys.len());
        md += "\n";
        // One precision per column, from its largest value.
        let digits: Vec<usize> = keys
            .iter()
            .map(|k| {
                let values = rows.iter().filter_map(|r| r.deploy_metrics.get(*k));
                digits_for(values.flat_map(|(sim, deploy)| [sim.mean, deploy.mean])).saturating_sub(1).max(1)
            })
            .collect();
        for r in rows {
            let _ = write!(md, "| {} |", r.method);
            for (k, &d) in keys.iter().zip(&digits) {
                let text = r
                    .deploy_metrics
                    .get(*k)
                    .map_or("–".to_string(), |(sim, deploy)| format!("{:.d$} → {:.d$}", sim.mean, deploy.mean));
                let _ = write!(md, " {text} |");
            }
            md += "\n";
        }
        md
    }

    /// Each trained row's environment steps per second and training wall time.
    fn cost_markdown(&self) -> String {
        let evaluated_through_filter =
            |r: &Row| self.filters.iter().any(|f| f.task == r.task && f.method == r.method && !f.trained);
        let rows: Vec<&Row> =
            self.rows.iter().filter(|r| r.steps_per_s.is_some() && !evaluated_through_filter(r)).collect();
        if rows.is_empty() {
            return String::new();
        }
        let mut md = String::from(
            "\n## Training cost\n\nEnvironment steps per second and wall minutes of each cell's training (its \
             iterations, not its evaluation), from its metrics; mean ± sd over the seeds. Each was measured while the \
             cell trained, on whichever machine and beside whatever load ran it, so compare rows that ran together.\n\n\
             | task | method | seeds | env steps/s | training (min) |\n|---|---|---|---|---|\n",
        );
        for r in rows {
            let (Some(fps), Some(minutes)) = (&r.steps_per_s, &r.train_minutes) else { continue };
            let _ = writeln!(
                md,
                "| {} | {} | {} | {:.0} ± {:.0} | {:.1} ± {:.1} |",
                r.task, r.method, fps.n, fps.mean, fps.sd, minutes.mean, minutes.sd
            );
        }
        md
    }

    /// The Pareto fronts: per task, the all-method front's points with their settings, then each
    /// method's return lost per 10 % of smoothness gained along its own front.
    fn fronts_markdown(&self) -> String {
        let mut md = String::new();
        if self.fronts.is_empty() {
            return md;
        }
        md += "\n## Pareto fronts (return ↑ against Sm ↓)\n\nA point is on a front when no other has both a higher return and a lower Sm. *Return lost per 10 % smoother*: along a method's front, from its highest-return point to its smoothest, the return given up per 10 % of Sm removed.\n";
        let mut tasks: Vec<&str> = self.fronts.iter().map(|f| f.task.as_str()).collect();
        tasks.dedup();
        for task in tasks {
            let of_task: Vec<&crate::pareto::Front> = self.fronts.iter().filter(|f| f.task == task).collect();
            let (dr, ds) = (
                digits_for(of_task.iter().flat_map(|f| f.points.iter().map(|p| p.return_mean))),
                digits_for(of_task.iter().flat_map(|f| f.points.iter().map(|p| p.sm_mean))) + 1,
            );
            let _ = write!(
                md,
                "\n### {task}: the front over all methods\n\n| method | settings | return | Sm |\n|---|---|---|---|\n"
            );
            for f in of_task.iter().filter(|f| f.method == "all") {
                for p in &f.points {
                    let settings: Vec<String> = p.settings.iter().map(|(k, v)| format!("{k} = {v}")).collect();
                    let settings = if settings.is_empty() { "(defaults)".to_string() } else { settings.join(", ") };
                    let _ = writeln!(
                        md,
                        "| {} | {settings} | {:.dr$} ± {:.dr$} | {:.ds$} ± {:.ds$} |",
                        p.method, p.return_mean, p.return_sd, p.sm_mean, p.sm_sd
                    );
                }
            }
            let _ = write!(
                md,
                "\n### {task}: each method's front\n\n| method | points on its front | of its grid points | return lost per 10 % smoother |\n|---|---|---|---|\n"
            );
            for f in of_task.iter().filter(|f| f.method != "all") {
                let grid =
                    self.rows.iter().filter(|r| r.task == task && crate::pareto::family(&r.method) == f.method).count();
                let lost = f.return_lost_per_10pct_smoother.map_or("–".to_string(), |v| format!("{v:.dr$}"));
                let _ = writeln!(md, "| {} | {} | {grid} | {lost} |", f.method, f.points.len());
            }
        }
        md
    }

    /// The action filters of the filter rows, with their delay.
    fn filters_markdown(&self) -> String {
        if self.filters.is_empty() {
            return String::new();
        }
        let mut md = String::from(
            "\n## Action filters\n\nRows `<method>+<filter>` evaluate the method's trained policy through a low-pass \
             filter on its clipped actions, at evaluation (and deployment) only; `<method>+trained-<filter>` trained \
             with it too. Their Sm is measured on the filtered actions, which are what the actuators get. The delay is \
             the filter's group delay at 0 Hz at the task's control rate.\n\n\
             | task | row | filter | where | delay (ms) |\n|---|---|---|---|---|\n",
        );
        for f in &self.filters {
            let place = if f.trained { "training and evaluation" } else { "evaluation only" };
            let _ = writeln!(md, "| {} | {} | {} | {place} | {:.0} |", f.task, f.method, f.filter, f.group_delay_ms);
        }
        md
    }

    pub fn markdown(&self) -> String {
        let scale = match self.sm_convention {
            Convention::Paper => "Sm on the seed paper's scale (|FFT| of env-unit actions, per episode)",
            Convention::Caps => "Sm on the CAPS code's scale (2/N·|FFT| of actions on [-1, 1])",
        };
        let mut md = format!(
            "# Results\n\nMean ± sd over seeds of each seed's evaluation mean, with a bootstrap 95 % interval of the mean. Best per task in bold (highest return, lowest Sm). {scale}.\n",
        );
        let with_paper = self.rows.iter().any(|r| r.paper.is_some());
        if with_paper {
            md += "\nThe paper's columns are its mean ± sd over 9 seeds; *gap* is (ours − paper) in the paper's sd, for the return and for the Sm ratio to Vanilla.\n";
        }
        let mut tasks: Vec<&str> = self.rows.iter().map(|r| r.task.as_str()).collect();
        tasks.dedup();
        let pm = |m: f64, sd: f64, d: usize| format!("{m:.d$} ± {sd:.d$}");
        let opt =
            |x: Option<f64>, d: usize| x.filter(|v| v.is_finite()).map_or("–".to_string(), |v| format!("{v:.d$}"));
        for task in tasks {
            let rows: Vec<&Row> = self.rows.iter().filter(|r| r.task == task).collect();
            let best_ret = rows.iter().map(|r| r.ret.mean).fold(f64::NEG_INFINITY, f64::max);
            let best_sm = rows.iter().map(|r| r.sm.mean).fold(f64::INFINITY, f64::min);
            let (dr, ds) =
                (digits_for(rows.iter().map(|r| r.ret.mean)), digits_for(rows.iter().map(|r| r.sm.mean)) + 1);
            if with_paper {
                let _ = write!(
                    md,
                    "\n## {task}\n\n| method | seeds | return ↑ | paper return | gap | Sm ↓ | paper Sm | Sm / Vanilla | paper Sm / Vanilla | gap |\n|---|---|---|---|---|---|---|---|---|---|\n"
                );
            } else {
                let _ = write!(
                    md,
                    "\n## {task}\n\n| method | seeds | return ↑ | Sm ↓ | Sm / Vanilla |\n|---|---|---|---|---|\n"
                );
            }
            for r in rows {
                let (ret, sm) = (cell(&r.ret, dr, r.ret.mean == best_ret), cell(&r.sm, ds, r.sm.mean == best_sm));
                if with_paper {
                    let gaps = r.gaps();
                    let _ = writeln!(
                        md,
                        "| {} | {} | {ret} | {} | {} | {sm} | {} | {} | {} | {} |",
                        r.method,
                        r.seeds.len(),
                        r.paper.map_or("–".into(), |p| pm(p.return_mean, p.return_sd, dr)),
                        opt(gaps.map(|g| g.0), 1),
                        r.paper.map_or("–".into(), |p| pm(p.sm_mean, p.sm_sd, ds)),
                        opt(r.sm_ratio, 2),
                        opt(r.paper_sm_ratio, 2),
                        opt(gaps.map(|g| g.1), 1),
                    );
                } else {
                    let _ =
                        writeln!(md, "| {} | {} | {ret} | {sm} | {} |", r.method, r.seeds.len(), opt(r.sm_ratio, 2));
                }
            }
        }
        md += &self.filters_markdown();
        md += &self.deployment_markdown();
        md += &self.fronts_markdown();
        let _ = write!(
            md,
            "\n## Against Vanilla\n\nTasks excluded: {}.\n\n| method | mean Sm improvement | worst-case return degradation |\n|---|---|---|\n",
            if self.excluded_tasks.is_empty() { "none".to_string() } else { self.excluded_tasks.join(", ") }
        );
        for h in &self.headlines {
            let _ = writeln!(
                md,
                "| {} | {:.1} % | {:.1} % ({}) |",
                h.method, h.smoothness_improvement_pct, h.worst_return_degradation_pct, h.worst_task
            );
        }
        md += &self.cost_markdown();
        if !self.missing_cells.is_empty() {
            let _ = write!(md, "\nUnfinished cells (not in the table): {}\n", self.missing_cells.join(", "));
        }
        md
    }

    /// One line per row. A sweep with a grid adds `base_method` and one column per axis (the
    /// row's value, empty where the axis does not concern its method) after the fixed ones.
    pub fn csv(&self) -> String {
        let mut axes: Vec<&str> = self.rows.iter().flat_map(|r| split_variant(&r.method).1).map(|(k, _)| k).collect();
        axes.sort_unstable();
        axes.dedup();
        let mut out = String::from(
            "task,method,seeds,return_mean,return_sd,return_ci_low,return_ci_high,sm_mean,sm_sd,sm_ci_low,sm_ci_high,sm_convention,sm_ratio,paper_return_mean,paper_return_sd,paper_sm_mean,paper_sm_sd,paper_sm_ratio",
        );
        if !axes.is_empty() {
            out += ",base_method";
            for a in &axes {
                out += &format!(",{a}");
            }
        }
        out += "\n";
        let num = |x: Option<f64>| x.map_or(String::new(), |v| v.to_string());
        for r in &self.rows {
            let _ = write!(
                out,
                "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
                r.task,
                csv_field(&r.method),
                r.seeds.len(),
                r.ret.mean,
                r.ret.sd,
                r.ret.ci_low,
                r.ret.ci_high,
                r.sm.mean,
                r.sm.sd,
                r.sm.ci_low,
                r.sm.ci_high,
                self.sm_convention.name(),
                num(r.sm_ratio),
                num(r.paper.map(|p| p.return_mean)),
                num(r.paper.map(|p| p.return_sd)),
                num(r.paper.map(|p| p.sm_mean)),
                num(r.paper.map(|p| p.sm_sd)),
                num(r.paper_sm_ratio),
            );
            if !axes.is_empty() {
                let (method, point) = split_variant(&r.method);
                out += &format!(",{method}");
                for a in &axes {
                    out += &format!(",{}", point.iter().find(|(k, _)| k == a).map_or("", |(_, v)| v));
                }
            }
            out += "\n";
        }
        out
    }
}

/// A finished cell with one 10-step evaluation episode, for tests of the report and figures.
#[cfg(test)]
pub(crate) fn fake_cell(task: &str, method: &str, seed: u64, ret: f64, sm: f64, dir: PathBuf) -> CellResult {
    let eval = EvalSummary {
        task: task.into(),
        episodes: 1,
        return_mean: ret,
        return_std: 0.0,
        sm_mean: sm,
        sm_std: 0.0,
        sm_episodes: 1,
        sm_caps_mean: sm / 20.0,
        sm_caps_std: 0.0,
        sm_caps_episodes: 1,
        median_length: 10,
        returns: vec![ret],
        lengths: vec![10],
        saturation: 0.0,
        task_metrics: Default::default(),
    };
    CellResult { task: task.into(), method: method.into(), seed, dir, eval, deploy: None, cost: None }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bootstrap_interval_brackets_the_mean_and_is_reproducible() {
        let v = [1.0, 2.0, 3.0, 4.0, 10.0];
        let s = Stat::of(&v, 2000);
        assert!((s.mean - 4.0).abs() < 1e-12);
        assert!(s.ci_low < s.mean && s.mean < s.ci_high && s.ci_low >= 1.0 && s.ci_high <= 10.0);
        assert_eq!(s, Stat::of(&v, 2000));
        let one = Stat::of(&[5.0], 100);
        assert_eq!((one.ci_low, one.ci_high, one.sd), (5.0, 5.0, 0.0));
    }

    fn result(task: &str, method: &str, seed: u64, ret: f64, sm: f64) -> CellResult {
        fake_cell(task, method, seed, ret, sm, PathBuf::new())
    }

    #[test]
    fn grid_points_are_rows_in_numeric_order_with_their_axes_in_the_csv() {
        let cells = vec![
            result("pendulum", "caps@caps.lambda_t=10", 0, -400.0, 0.2),
            result("pendulum", "caps@caps.lambda_t=0.1", 0, -160.0, 0.6),
            result("pendulum", "caps@caps.lambda_t=0.03", 0, -150.0, 0.9),
            result("pendulum", "vanilla", 0, -145.0, 1.1),
            result("pendulum", "l2c2@l2c2.lambda_upper=1,ppo.learning_rate=0.001", 0, -170.0, 1.0),
        ];
        let r = build(&cells, vec![], &[], Convention::Paper);
        let methods: Vec<&str> = r.rows.iter().map(|r| r.method.as_str()).collect();
        assert_eq!(
            methods,
            [
                "vanilla",
                "caps@caps.lambda_t=0.03",
                "caps@caps.lambda_t=0.1",
                "caps@caps.lambda_t=10",
                "l2c2@l2c2.lambda_upper=1,ppo.learning_rate=0.001"
            ]
        );
        let csv = r.csv();
        let mut lines = csv.lines();
        let header = lines.next().unwrap();
        assert!(header.ends_with(",base_method,caps.lambda_t,l2c2.lambda_upper,ppo.learning_rate"), "{header}");
        let width = header.split(',').count();
        let rows: Vec<&str> = lines.collect();
        assert!(
            rows[1].starts_with("pendulum,caps@caps.lambda_t=0.03,") && rows[1].ends_with(",caps,0.03,,"),
            "{}",
            rows[1]
        );
        // A point of two axes holds a comma, so its method field is quoted.
        assert!(rows[4].starts_with("pendulum,\"l2c2@l2c2.lambda_upper=1,ppo.learning_rate=0.001\","), "{}", rows[4]);
        assert!(rows[4].ends_with(",l2c2,,1,0.001"), "{}", rows[4]);
        assert_eq!(rows[0].split(',').count(), width, "an unquoted row has every column");
        let md = r.markdown();
        assert!(md.contains("## Pareto fronts") && md.contains("| caps | caps.lambda_t = 0.03 |"), "{md}");
        let headlines: Vec<&str> = r.headlines.iter().map(|h| h.method.as_str()).collect();
        assert_eq!(headlines, methods[1..], "the headlines in the rows' order");
        // Without a grid, neither the columns nor the section.
        let plain = build(&cells[3..4], vec![], &[], Convention::Paper);
        assert!(!plain.csv().contains("base_method") && !plain.markdown().contains("Pareto"));
    }

    #[test]
    fn deployments_get_their_own_table_beside_the_evaluation() {
        let deployed = |c: CellResult, ret: f64, sm: f64| {
            let mut held_out = c.eval.clone();
            (held_out.return_mean, held_out.sm_mean) = (ret, sm);
            held_out.task_metrics = [("fall".to_string(), 0.5 + c.seed as f64 / 10.0)].into();
            let mut nominal = c.eval.clone();
            (nominal.return_mean, nominal.sm_mean) = (c.eval.return_mean - 1.0, c.eval.sm_mean / 2.0);
            // Only nominal has vx_error, so it has no sim → deploy column.
            nominal.task_metrics = [("fall".to_string(), 0.1), ("vx_error".to_string(), 0.2)].into();
            CellResult { deploy: Some(crate::deploy::DeploySummary { held_out, nominal }), ..c }
        };
        let cells = vec![
            deployed(result("velocity", "vanilla", 0, 10.0, 2.0), 6.0, 3.0),
            deployed(result("velocity", "vanilla", 1, 12.0, 2.0), 8.0, 3.0),
            result("velocity", "lipsnet_l2c2", 0, 11.0, 1.0),
        ];
        let r = build(&cells, vec![], &[], Convention::Paper);
        let vanilla = r.rows.iter().find(|r| r.method == "vanilla").unwrap();
        assert_eq!(vanilla.deploy_ret.as_ref().unwrap().mean, 7.0);
        assert!(r.rows.iter().find(|r| r.method == "lipsnet_l2c2").unwrap().deploy_sm.is_none());
        let md = r.markdown();
        assert!(md.contains("deployment on held-out dynamics"), "{md}");
        assert!(
            md.contains("| vanilla | 2 | 10.00 ± 1.00 | 7.00 ± 1.00 | 1.0000 ± 0.0000 | 3.0000 ± 0.0000 | 3.00 |"),
            "{md}"
        );
        let section = md.split("deployment on held-out dynamics").nth(1).unwrap().split("## Against").next().unwrap();
        assert!(!section.contains("lipsnet_l2c2"), "undeployed rows stay out of that table: {section}");
        assert!(section.contains("| method | fall |\n|---|---|\n| vanilla | 0.100 → 0.550 |\n"), "{section}");
        assert!(!section.contains("vx_error"), "{section}");
        let tmp = tempfile::tempdir().unwrap();
        let written = crate::plots::write_all(tmp.path(), &r, &[]).unwrap();
        assert!(written.iter().any(|p| p.ends_with("deploy_velocity.svg")), "{written:?}");
    }

    #[test]
    fn training_cost_sums_each_iterations_steps_over_its_rate() {
        let tmp = tempfile::tempdir().unwrap();
        // 1000 steps at 500/s, 1000 at 250/s; iteration 2 was written twice by a resume, and
        // the last row of it wins; the NaN row is skipped.
        let metrics = "iteration,timesteps,fps\n1,1000,500\n2,2000,100\n2,2000,250\n3,nan,1\n";
        std::fs::write(tmp.path().join(run::METRICS), metrics).unwrap();
        let cost = training_cost(tmp.path()).unwrap();
        assert_eq!(cost, TrainingCost { steps: 2000.0, seconds: 6.0 });
        let no_fps = tempfile::tempdir().unwrap();
        std::fs::write(no_fps.path().join(run::METRICS), "iteration,timesteps\n1,1000\n").unwrap();
        assert_eq!(training_cost(no_fps.path()), None);
        let err = metric_columns(no_fps.path(), &["fps"]).unwrap_err().to_string();
        assert!(err.contains("the header lacks fps"), "{err}");

        let with_cost =
            |c: CellResult, steps: f64, seconds: f64| CellResult { cost: Some(TrainingCost { steps, seconds }), ..c };
        let cells = vec![
            with_cost(result("velocity", "vanilla", 0, 10.0, 2.0), 6000.0, 60.0),
            with_cost(result("velocity", "vanilla", 1, 12.0, 2.0), 6000.0, 120.0),
            result("velocity", "caps", 0, 11.0, 1.0),
        ];
        let r = build(&cells, vec![], &[], Convention::Paper);
        let vanilla = r.rows.iter().find(|r| r.method == "vanilla").unwrap();
        assert_eq!(vanilla.steps_per_s.as_ref().map(|s| s.mean), Some(75.0));
        let md = r.markdown();
        assert!(
            md.contains("## Training cost") && md.contains("| velocity | vanilla | 2 | 75 ± 25 | 1.5 ± 0.5 |"),
            "{md}"
        );
        assert!(!md.split("## Training cost").nth(1).unwrap().contains("caps"), "{md}");
    }

    #[test]
    fn a_row_is_measured_against_vanilla_at_the_grid_values_they_share() {
        // A sweep over an axis every method has (ppo.ent_coef) gives a Vanilla per value; one over
        // CAPS's weight leaves Vanilla plain.
        let cells = vec![
            result("v", "vanilla@ppo.ent_coef=0.0", 0, 10.0, 4.0),
            result("v", "vanilla@ppo.ent_coef=0.01", 0, 10.0, 8.0),
            result("v", "vanilla+trained-ema(0.6)@ppo.ent_coef=0.0", 0, 5.0, 1.0),
            result("v", "vanilla+trained-ema(0.6)@ppo.ent_coef=0.01", 0, 5.0, 1.0),
            result("p", "vanilla", 0, -100.0, 2.0),
            result("p", "caps@caps.lambda_t=0.1", 0, -100.0, 1.0),
        ];
        let r = build(&cells, vec![], &[], Convention::Paper);
        let ratio = |m: &str| r.rows.iter().find(|r| r.method == m).unwrap().sm_ratio;
        assert_eq!(ratio("vanilla@ppo.ent_coef=0.01"), Some(1.0));
        assert_eq!(ratio("vanilla+trained-ema(0.6)@ppo.ent_coef=0.0"), Some(0.25));
        assert_eq!(ratio("vanilla+trained-ema(0.6)@ppo.ent_coef=0.01"), Some(0.125));
        assert_eq!(ratio("caps@caps.lambda_t=0.1"), Some(0.5));
        let headlines: Vec<(&str, f64)> =
            r.headlines.iter().map(|h| (h.method.as_str(), h.smoothness_improvement_pct)).collect();
        assert_eq!(
            headlines,
            [
                ("caps@caps.lambda_t=0.1", 50.0),
                ("vanilla+trained-ema(0.6)@ppo.ent_coef=0.0", 75.0),
                ("vanilla+trained-ema(0.6)@ppo.ent_coef=0.01", 87.5)
            ],
            "the Vanilla rows themselves get none"
        );
    }

    #[test]
    fn headline_figures_follow_the_paper_definitions() {
        let cells = vec![
            result("a", "vanilla", 0, -100.0, 1.0),
            result("a", "caps", 0, -110.0, 0.5),
            result("b", "vanilla", 0, 50.0, 2.0),
            result("b", "caps", 0, 49.0, 1.5),
            result("c", "vanilla", 0, 10.0, 1.0),
            result("c", "caps", 0, 0.0, 0.0),
        ];
        let r = build(&cells, vec![], &["c".to_string()], Convention::Paper);
        let h = &r.headlines[0];
        assert_eq!(h.method, "caps");
        // improvements 50 % and 25 % → 37.5 %; degradations 10 % (a) and 2 % (b); c excluded
        assert!((h.smoothness_improvement_pct - 37.5).abs() < 1e-9);
        assert!((h.worst_return_degradation_pct - 10.0).abs() < 1e-9 && h.worst_task == "a");
        let md = r.markdown();
        assert!(md.contains("Tasks excluded: c."), "{md}");
        assert!(md.contains("| vanilla | 1 | **-100.0"), "best return bold: {md}");
        assert!(md.contains("| caps | 1 | -110.0") && md.contains("**0.5000"), "best Sm bold: {md}");
        assert_eq!(r.csv().lines().count(), 1 + 6);
        assert!(!md.contains("paper return"), "no paper columns for tasks the paper lacks");
    }

    #[test]
    fn paper_cells_stand_beside_ours_with_gaps_in_the_papers_sd() {
        // Ours: Vanilla 2 paper-sd above the paper's return; CAPS at Sm ratio 0.5 against the paper's 0.73/0.77.
        let cells = vec![
            result("pendulum", "vanilla", 0, -944.0 + 2.0 * 57.0, 0.8),
            result("pendulum", "caps", 0, -940.0, 0.4),
        ];
        let r = build(&cells, vec![], &[], Convention::Paper);
        let (ret_gap, _) = r.rows[0].gaps().unwrap();
        assert!((ret_gap - 2.0).abs() < 1e-12, "{ret_gap}");
        let (ret_gap, ratio_gap) = r.rows[1].gaps().unwrap();
        let paper_ratio = 0.73 / 0.77;
        assert!(ret_gap.abs() < 1e-12);
        assert!((ratio_gap - (0.5 - paper_ratio) / (paper_ratio * 0.06 / 0.73)).abs() < 1e-9, "{ratio_gap}");
        let md = r.markdown();
        assert!(md.contains("paper return") && md.contains("-944.0 ± 57.0") && md.contains("| 2.0 |"), "{md}");
        assert!(r.csv().lines().nth(2).unwrap().contains(",paper,0.5,-940,51,0.73,0.06,"), "{}", r.csv());
    }
}
