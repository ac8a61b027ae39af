//! Streams to the rerun viewer (`--rerun`) or a recording (`--rrd FILE`): per-iteration training
//! scalars, and per evaluation episode the actions (env units), their FFT spectra (the ones Sm is
//! computed from, in the chosen Sm convention) and the 3D rollout of every MuJoCo geom. Built
//! with the `rerun` feature (default).

use crate::eval::{self, EvalSummary};
use crate::policy::Policy;
use crate::ppo::IterationMetrics;
use crate::smoothness::Convention;
use anyhow::{Result, bail};
use std::path::Path;

/// Where a recording goes.
#[derive(Debug, Clone, Default)]
pub struct Target {
    /// Spawn (or reuse) a viewer from PATH (`pip install rerun-sdk==0.36.3`).
    pub viewer: bool,
    /// Save a recording to this file.
    pub rrd: Option<std::path::PathBuf>,
}

impl Target {
    pub fn is_set(&self) -> bool {
        self.viewer || self.rrd.is_some()
    }
}

pub struct Inspector {
    rec: viz::Recorder,
    /// Which Sm scale the logged spectra use (the paper's by default).
    pub convention: Convention,
}

impl Inspector {
    /// `None` when the target asks for nothing.
    pub fn open(target: &Target, app: &str) -> Result<Option<Self>> {
        let rec = match (&target.rrd, target.viewer) {
            (None, false) => return Ok(None),
            (Some(path), false) => viz::Recorder::to_file(path, app)?,
            (None, true) => viz::Recorder::spawn(app)?,
            (Some(_), true) => bail!("give either --rerun or --rrd FILE, not both"),
        };
        Ok(Some(Self { rec, convention: Convention::default() }))
    }

    /// Every numeric metric of an iteration as `train/<name>`.
    pub fn training(&self, m: &IterationMetrics, extra: &[(String, f64)]) -> Result<()> {
        let value = serde_json::to_value(m)?;
        let mut scalars: Vec<(String, f64)> = value
            .as_object()
            .into_iter()
            .flatten()
            .filter(|(k, _)| *k != "iteration" && *k != "timesteps")
            .filter_map(|(k, v)| v.as_f64().map(|x| (k.clone(), x)))
            .filter(|(_, x)| x.is_finite())
            .collect();
        scalars.extend(extra.iter().cloned());
        self.rec.training(m.iteration as u64, m.timesteps as u64, &scalars)
    }

    /// Run `episodes` deterministic evaluation episodes with frames and log each one, numbered
    /// from `first_index` (a sweep recording numbers the episodes of all its cells in turn).
    pub fn episodes(
        &self,
        policy: &Policy,
        task: &tasks::TaskParams,
        seed: u64,
        episodes: usize,
    ) -> Result<EvalSummary> {
        self.episodes_from(policy, task, seed, episodes, 0)
    }

    pub fn episodes_from(
        &self,
        policy: &Policy,
        task: &tasks::TaskParams,
        seed: u64,
        episodes: usize,
        first_index: usize,
    ) -> Result<EvalSummary> {
        let eps = eval::run_episodes_recorded(policy, task, seed, episodes, true)?;
        self.log_episodes(task, &eps, first_index)
    }

    /// Log recorded episodes of `task` (numbered from `first_index`) and summarise them.
    pub fn log_episodes(
        &self,
        task: &tasks::TaskParams,
        eps: &[eval::Episode],
        first_index: usize,
    ) -> Result<EvalSummary> {
        let probe = tasks::make_with(task)?;
        let control_dt = probe.spec().control_dt;
        let action_space = probe.spec().action.clone();
        let geoms = probe.physics().map(|d| viz::geom_shapes(d.model())).unwrap_or_default();
        let action_names = probe.physics().map(|d| viz::actuator_names(d.model())).unwrap_or_default();
        for (k, ep) in eps.iter().enumerate() {
            let signal = eval::convention_actions(&ep.actions, &action_space, self.convention);
            let spectra = self.convention.spectra(&signal);
            let freqs = crate::smoothness::bin_frequencies(spectra.first().map_or(0, |s| s.len()), 1.0 / control_dt);
            self.rec.episode(&viz::EpisodeLog {
                index: first_index + k,
                control_dt,
                actions: &ep.actions,
                action_names: &action_names,
                rewards: &ep.rewards,
                spectra: &spectra,
                frequencies_hz: &freqs,
                frames: &ep.frames,
                geoms: &geoms,
            })?;
        }
        self.rec.flush()?;
        Ok(eval::summarize(&task.name, eps, &action_space))
    }

    /// A finished cell's training curve from its metrics.csv, as `train/<label>/<metric>`.
    pub fn training_history(&self, label: &str, metrics_csv: &Path) -> Result<()> {
        let text = std::fs::read_to_string(metrics_csv)?;
        let mut lines = text.lines();
        let header: Vec<&str> = lines.next().unwrap_or_default().split(',').collect();
        let col = |name: &str| header.iter().position(|h| *h == name);
        let (Some(it), Some(ts)) = (col("iteration"), col("timesteps")) else {
            bail!("{} has no iteration/timesteps columns", metrics_csv.display());
        };
        for line in lines {
            let cells: Vec<f64> = line.split(',').map(|c| c.parse::<f64>().unwrap_or(f64::NAN)).collect();
            let scalars: Vec<(String, f64)> = header
                .iter()
                .zip(&cells)
                .enumerate()
                .filter(|(j, (_, v))| *j != it && *j != ts && v.is_finite())
                .map(|(_, (h, v))| (format!("{label}/{h}"), *v))
                .collect();
            self.rec.training(cells[it] as u64, cells[ts] as u64, &scalars)?;
        }
        Ok(())
    }

    pub fn flush(&self) -> Result<()> {
        self.rec.flush()
    }
}

/// Fail clearly when `path`'s folder does not exist (rerun would only log the error).
pub fn check_rrd_path(path: &Path) -> Result<()> {
    match path.parent().filter(|p| !p.as_os_str().is_empty()) {
        Some(dir) if !dir.is_dir() => bail!("--rrd {}: folder {} does not exist", path.display(), dir.display()),
        _ => Ok(()),
    }
}
