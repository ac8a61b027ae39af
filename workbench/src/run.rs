//! A run directory: what `train` writes and `eval` reads.
//!
//! `config.toml` (resolved configuration), `metrics.csv` (one row per PPO iteration, appended
//! as training goes), `model.safetensors` (the final policy) and `eval.json`. Final files are
//! written to a temporary name and renamed, so a file that exists is complete.

use crate::config::TrainConfig;
use crate::eval::{self, EvalSummary};
use crate::policy::Policy;
use crate::ppo::{IterationMetrics, Trainer};
use anyhow::{Context, Result, bail};
use indicatif::{ProgressBar, ProgressStyle};
use methods::Rng;
use rand::SeedableRng;
use std::io::Write;
use std::path::{Path, PathBuf};

pub const CONFIG: &str = "config.toml";
pub const METRICS: &str = "metrics.csv";
pub const MODEL: &str = "model.safetensors";
pub const EVAL: &str = "eval.json";

/// Write `contents` to `path` atomically (temporary file in the same folder, then rename).
pub fn write_atomic(path: &Path, contents: &[u8]) -> Result<()> {
    let tmp = path.with_extension(format!("{}.partial", path.extension().and_then(|e| e.to_str()).unwrap_or("")));
    std::fs::write(&tmp, contents).with_context(|| format!("cannot write {}", tmp.display()))?;
    std::fs::rename(&tmp, path).with_context(|| format!("cannot move {} into place", path.display()))?;
    Ok(())
}

/// Appends one CSV row per iteration; the header comes from the first row's field names.
struct MetricsCsv {
    file: std::fs::File,
    wrote_header: bool,
}

impl MetricsCsv {
    fn create(path: &Path) -> Result<Self> {
        let file = std::fs::File::create(path).with_context(|| format!("cannot create {}", path.display()))?;
        Ok(Self { file, wrote_header: false })
    }

    fn append(&mut self, m: &IterationMetrics) -> Result<()> {
        let value = serde_json::to_value(m)?;
        let fields = value.as_object().expect("metrics serialise as an object");
        if !self.wrote_header {
            writeln!(self.file, "{}", fields.keys().cloned().collect::<Vec<_>>().join(","))?;
            self.wrote_header = true;
        }
        let cells: Vec<String> = fields
            .values()
            .map(|v| match v {
                serde_json::Value::Null => "nan".to_string(),
                other => other.to_string(),
            })
            .collect();
        writeln!(self.file, "{}", cells.join(","))?;
        self.file.flush()?;
        Ok(())
    }
}

/// A progress bar over environment steps, hidden when stderr is not a terminal.
pub fn progress_bar(total: u64, label: &str) -> ProgressBar {
    let bar = ProgressBar::new(total);
    bar.set_style(
        ProgressStyle::with_template(
            "{prefix} [{elapsed_precise}] {wide_bar} {pos}/{len} steps ({per_sec}, eta {eta}) {msg}",
        )
        .expect("valid template"),
    );
    bar.set_prefix(label.to_string());
    bar
}

/// Train `cfg` into `out` (which must not hold a run already), then evaluate.
pub fn train(cfg: &TrainConfig, out: &Path, show_progress: bool) -> Result<EvalSummary> {
    cfg.validate()?;
    if out.join(CONFIG).exists() {
        bail!("{} already holds a run; choose another --out (finished results are never overwritten)", out.display());
    }
    let (method, warnings) = cfg.resolved_method()?;
    for w in &warnings {
        eprintln!("warning: {w}");
    }
    let mut trainer = Trainer::new(&cfg.task, cfg.ppo.clone(), method, cfg.seed)?;
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    write_atomic(&out.join(CONFIG), cfg.to_toml().as_bytes())?;
    let mut csv = MetricsCsv::create(&out.join(METRICS))?;
    let bar = if show_progress {
        progress_bar(cfg.total_timesteps as u64, &format!("{} {} s{}", cfg.task, cfg.method, cfg.seed))
    } else {
        ProgressBar::hidden()
    };
    let mut csv_error = None;
    trainer.run(cfg.total_timesteps, &mut |m| {
        if let Err(e) = csv.append(m) {
            csv_error.get_or_insert(e);
        }
        bar.set_position(m.timesteps.min(cfg.total_timesteps) as u64);
        bar.set_message(format!("return {:.1}", m.ep_return_mean));
    })?;
    if let Some(e) = csv_error {
        return Err(e);
    }
    bar.finish_and_clear();
    save_model(&trainer.policy, &out.join(MODEL))?;
    let summary = eval::evaluate(&trainer.policy, &cfg.task, cfg.seed, cfg.eval_episodes)?;
    write_atomic(&out.join(EVAL), serde_json::to_string_pretty(&summary)?.as_bytes())?;
    Ok(summary)
}

fn save_model(policy: &Policy, path: &Path) -> Result<()> {
    let tmp = path.with_extension("safetensors.partial");
    policy.save(&tmp)?;
    std::fs::rename(&tmp, path)?;
    Ok(())
}

/// A finished run loaded back: its configuration and policy.
pub struct LoadedRun {
    pub dir: PathBuf,
    pub config: TrainConfig,
    pub policy: Policy,
}

pub fn load(dir: &Path) -> Result<LoadedRun> {
    let cfg_path = dir.join(CONFIG);
    let text = std::fs::read_to_string(&cfg_path).with_context(|| {
        format!("{} is not a run directory (no {CONFIG}); train one with `workbench train`", dir.display())
    })?;
    let config = TrainConfig::from_toml(&text, &cfg_path.display().to_string())?;
    config.validate()?;
    let model = dir.join(MODEL);
    if !model.exists() {
        bail!("{} has no {MODEL}: the run did not finish", dir.display());
    }
    let spec = tasks::make(&config.task)?.spec().clone();
    // The initial weights are overwritten by the checkpoint; the seed only fixes the shapes.
    let (method, _) = config.resolved_method()?;
    let policy = Policy::new(
        spec.obs_dim(),
        spec.act_dim(),
        &config.ppo,
        method.architecture,
        &method.params,
        &mut Rng::seed_from_u64(0),
    )?;
    policy.load(&model).with_context(|| format!("cannot load {}", model.display()))?;
    Ok(LoadedRun { dir: dir.to_path_buf(), config, policy })
}
