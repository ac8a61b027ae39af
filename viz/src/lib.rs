//! Rerun logging for the workbench: training scalars, evaluation episodes (actions, rewards,
//! action spectra) and MuJoCo geometry, to an `.rrd` file or a live viewer.
//!
//! Plain data in, no workbench types: the workbench depends on this crate, not the reverse.
//!
//! Entity layout (part of the contract; the tests read it back):
//! - `train/<name>`: `Scalars`, one row per [`Recorder::training`] call, on the sequence
//!   timelines `iteration` and `timesteps`; static `SeriesLines` named `<name>`.
//! - `eval/episode_<k>/actions/dim_<j>` and `eval/episode_<k>/reward`: `Scalars`, one row per
//!   control step, on the sequence timeline `step` and the duration timeline `sim_time`
//!   (`step · control_dt` seconds).
//! - `eval/episode_<k>/spectrum/dim_<j>`: static `BarChart` of the amplitude spectrum, its
//!   abscissa the bin frequencies in Hz.
//! - `world/episode_<k>/geom_<i>_<name>`: static shape in the geom's local frame, plus a
//!   `Transform3D` per control step (`step`/`sim_time`) from `geom_xpos`/`geom_xmat`.
//! - `world`: static `ViewCoordinates` (right-handed, Z up, as MuJoCo).

pub mod blueprint;
pub mod geom;
pub mod read;

/// The rerun SDK this crate logs with (for callers that read recordings back).
pub use rerun;

pub use geom::{GeomFrame, GeomKind, GeomShape, geom_entity_name, geom_frame, geom_shapes, mat_to_quat_xyzw};

use anyhow::{Context, Result, bail};
use rerun::{
    BarChart, RecordingStream, RecordingStreamBuilder, Scalars, SeriesLines, SpawnOptions, TimeColumn, Transform3D,
};
use std::collections::HashSet;
use std::path::Path;
use std::sync::Mutex;

/// Timeline of training iterations (sequence).
pub const TIMELINE_ITERATION: &str = "iteration";
/// Timeline of environment timesteps consumed by training (sequence).
pub const TIMELINE_TIMESTEPS: &str = "timesteps";
/// Timeline of control steps within an evaluation episode (sequence).
pub const TIMELINE_STEP: &str = "step";
/// Simulated time within an evaluation episode (duration, `step · control_dt`).
pub const TIMELINE_SIM_TIME: &str = "sim_time";

/// One evaluation episode, as plain slices.
#[derive(Debug, Clone, Copy)]
pub struct EpisodeLog<'a> {
    /// Evaluation episode number (the `<k>` of the entity paths).
    pub index: usize,
    /// Seconds per control step.
    pub control_dt: f64,
    /// `[step][dim]`, on `[-1, 1]`.
    pub actions: &'a [Vec<f64>],
    /// One per control step.
    pub rewards: &'a [f64],
    /// `[dim][bin]` amplitude spectrum of the actions (what the smoothness metric uses).
    pub spectra: &'a [Vec<f64>],
    /// Frequency of each bin, Hz.
    pub frequencies_hz: &'a [f64],
    /// One per control step; empty for analytic tasks.
    pub frames: &'a [GeomFrame],
    /// Static shapes, indexed as the frames' `pos`/`mat`.
    pub geoms: &'a [GeomShape],
}

/// A rerun recording (file or viewer) with the workbench's entity layout.
pub struct Recorder {
    rec: RecordingStream,
    /// `train/<name>` entities whose static `SeriesLines` has been logged.
    styled: Mutex<HashSet<String>>,
}

impl Recorder {
    fn builder(app: &str) -> Result<RecordingStreamBuilder> {
        let id =
            rerun::ApplicationId::try_new(app).map_err(|e| anyhow::anyhow!("rerun application id {app:?}: {e}"))?;
        // Explicitly asked for, so the `RERUN` environment variable does not switch it off.
        Ok(RecordingStreamBuilder::new(id).enabled(true).with_default_blueprint(blueprint::default_blueprint()))
    }

    fn new(rec: RecordingStream) -> Result<Self> {
        rec.log_static("world", &rerun::ViewCoordinates::RIGHT_HAND_Z_UP())?;
        Ok(Self { rec, styled: Mutex::new(HashSet::new()) })
    }

    /// Record to an `.rrd` file (created or truncated), with the default blueprint.
    pub fn to_file(path: &Path, app: &str) -> Result<Self> {
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        }
        let rec = Self::builder(app)?.save(path).with_context(|| format!("opening rerun file {}", path.display()))?;
        Self::new(rec)
    }

    /// Start a Rerun viewer (the `rerun` executable on `PATH`) and stream to it; if a viewer
    /// already listens on the default port (9876), stream to that one.
    pub fn spawn(app: &str) -> Result<Self> {
        Self::spawn_with(app, &SpawnOptions::default())
    }

    /// [`Recorder::spawn`] with rerun's options: another `port` (a viewer listening there is
    /// reused, else one is started listening there) or `executable_path`.
    pub fn spawn_with(app: &str, opts: &SpawnOptions) -> Result<Self> {
        let rec = Self::builder(app)?.spawn_opts(opts).with_context(|| {
            format!(
                "could not start the Rerun viewer `{}` on port {}: it needs the `rerun` executable on PATH, \
                 version 0.36.3 (`pip install rerun-sdk==0.36.3`); or record to a file instead",
                opts.executable_path(),
                opts.port
            )
        })?;
        Self::new(rec)
    }

    /// Stream to a running viewer over gRPC; `None` is the local default
    /// (`rerun+http://127.0.0.1:9876/proxy`).
    pub fn connect(app: &str, url: Option<&str>) -> Result<Self> {
        let url = url.unwrap_or(rerun::DEFAULT_CONNECT_URL).to_owned();
        let rec = Self::builder(app)?
            .connect_grpc_opts(url.clone())
            .with_context(|| format!("connecting to Rerun at {url}"))?;
        Self::new(rec)
    }

    /// The underlying stream, for anything this API does not cover.
    pub fn stream(&self) -> &RecordingStream {
        &self.rec
    }

    /// One training iteration's scalars, each at `train/<name>`.
    pub fn training(&self, iteration: u64, timesteps: u64, scalars: &[(String, f64)]) -> Result<()> {
        let new: Vec<&str> = {
            let mut styled = self.styled.lock().expect("viz style set poisoned");
            scalars.iter().map(|(n, _)| n.as_str()).filter(|n| styled.insert((*n).to_owned())).collect()
        };
        // Rerun must not be called with a mutex held (it uses rayon inside), hence two passes.
        for name in new {
            self.rec.log_static(format!("train/{name}"), &SeriesLines::new().with_names([name]))?;
        }
        // Row-wise logging goes through rerun's batcher, which packs many iterations into one
        // chunk (a chunk per scalar per iteration costs ~1.2 kB each in the file).
        self.rec.set_time_sequence(TIMELINE_ITERATION, to_i64(iteration));
        self.rec.set_time_sequence(TIMELINE_TIMESTEPS, to_i64(timesteps));
        let logged = scalars
            .iter()
            .try_for_each(|(name, value)| self.rec.log(format!("train/{name}"), &Scalars::single(*value)));
        // The time set above is this thread's; leave nothing behind for other logging.
        self.rec.reset_time();
        Ok(logged?)
    }

    /// One evaluation episode: actions, rewards, spectra and (if any) geometry.
    pub fn episode(&self, ep: &EpisodeLog) -> Result<()> {
        validate(ep)?;
        let k = ep.index;
        let steps = |n: usize| {
            [
                TimeColumn::new_sequence(TIMELINE_STEP, (0..n).map(|i| i as i64)),
                TimeColumn::new_duration_secs(TIMELINE_SIM_TIME, (0..n).map(|i| i as f64 * ep.control_dt)),
            ]
        };

        let dims = ep.actions.first().map_or(0, Vec::len);
        for j in 0..dims {
            let path = format!("eval/episode_{k}/actions/dim_{j}");
            self.rec.log_static(path.as_str(), &SeriesLines::new().with_names([format!("episode {k} dim {j}")]))?;
            let values: Vec<f64> = ep.actions.iter().map(|a| a[j]).collect();
            self.rec.send_columns(path, steps(values.len()), Scalars::new(values).columns_of_unit_batches()?)?;
        }
        if !ep.rewards.is_empty() {
            let path = format!("eval/episode_{k}/reward");
            self.rec.log_static(path.as_str(), &SeriesLines::new().with_names([format!("episode {k} reward")]))?;
            self.rec.send_columns(
                path,
                steps(ep.rewards.len()),
                Scalars::new(ep.rewards.iter().copied()).columns_of_unit_batches()?,
            )?;
        }

        for (j, amp) in ep.spectra.iter().enumerate() {
            self.rec.log_static(
                format!("eval/episode_{k}/spectrum/dim_{j}"),
                &BarChart::new(amp.as_slice()).with_abscissa(ep.frequencies_hz),
            )?;
        }

        for (i, shape) in ep.geoms.iter().enumerate() {
            let path = format!("world/episode_{k}/{}", geom_entity_name(i, &shape.name));
            if let Some(arch) = geom::shape_archetype(shape) {
                self.rec.log_static(path.as_str(), arch.as_ref())?;
            }
            if ep.frames.is_empty() {
                continue;
            }
            let translations = ep.frames.iter().map(|f| f.pos[i].map(|v| v as f32));
            let quaternions = ep.frames.iter().map(|f| geom::rerun_quat(&f.mat[i]));
            let transform = Transform3D::new().with_many_translation(translations).with_many_quaternion(quaternions);
            self.rec.send_columns(path, steps(ep.frames.len()), transform.columns_of_unit_batches()?)?;
        }
        Ok(())
    }

    /// Block until everything logged so far reached the sink (written to the file / sent).
    pub fn flush(&self) -> Result<()> {
        self.rec.flush_blocking().context("flushing the rerun recording")?;
        Ok(())
    }
}

fn to_i64(v: u64) -> i64 {
    i64::try_from(v).unwrap_or(i64::MAX)
}

fn validate(ep: &EpisodeLog) -> Result<()> {
    let k = ep.index;
    if !(ep.control_dt.is_finite() && ep.control_dt >= 0.0) {
        bail!("episode {k}: control_dt {} is not a finite non-negative duration", ep.control_dt);
    }
    let dims = ep.actions.first().map_or(0, Vec::len);
    if let Some(t) = ep.actions.iter().position(|a| a.len() != dims) {
        bail!("episode {k}: action at step {t} has {} dims, step 0 has {dims}", ep.actions[t].len());
    }
    if let Some(j) = ep.spectra.iter().position(|s| s.len() != ep.frequencies_hz.len()) {
        bail!(
            "episode {k}: spectrum of dim {j} has {} bins but there are {} frequencies",
            ep.spectra[j].len(),
            ep.frequencies_hz.len()
        );
    }
    let n = ep.geoms.len();
    if let Some(t) = ep.frames.iter().position(|f| f.pos.len() != n || f.mat.len() != n) {
        let f = &ep.frames[t];
        bail!("episode {k}: frame {t} has {} positions and {} matrices for {n} geoms", f.pos.len(), f.mat.len());
    }
    Ok(())
}
