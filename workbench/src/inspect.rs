//! Streams to the rerun viewer (`--rerun`) or a recording (`--rrd FILE`): per-iteration training
//! scalars, and per evaluation episode the actions, their FFT spectra (the ones Sm is computed
//! from) and the 3D rollout of every MuJoCo geom. Built with the `rerun` feature (default).

use crate::eval::{self, EvalSummary};
use crate::policy::Policy;
use crate::ppo::IterationMetrics;
use crate::smoothness;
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
        Ok(Some(Self { rec }))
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

    /// Run `episodes` deterministic evaluation episodes with frames and log each one.
    pub fn episodes(&self, policy: &Policy, task: &str, seed: u64, episodes: usize) -> Result<EvalSummary> {
        let eps = eval::run_episodes_recorded(policy, task, seed, episodes, true)?;
        let probe = tasks::make(task)?;
        let control_dt = probe.spec().control_dt;
        let geoms = probe.physics().map(|d| viz::geom_shapes(d.model())).unwrap_or_default();
        for (k, ep) in eps.iter().enumerate() {
            let spectra = smoothness::spectra(&ep.actions);
            let freqs = smoothness::bin_frequencies(spectra.first().map_or(0, |s| s.len()), 1.0 / control_dt);
            self.rec.episode(&viz::EpisodeLog {
                index: k,
                control_dt,
                actions: &ep.actions,
                rewards: &ep.rewards,
                spectra: &spectra,
                frequencies_hz: &freqs,
                frames: &ep.frames,
                geoms: &geoms,
            })?;
        }
        self.rec.flush()?;
        Ok(eval::summarize(task, &eps))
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
