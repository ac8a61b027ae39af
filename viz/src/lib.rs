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
//!   (`step · control_dt` seconds). Actions are in the task's own units; each dim's static
//!   `SeriesLines` is named after its actuator (or `dim <j>`).
//! - `eval/episode_<k>/spectrum/dim_<j>`: static `BarChart` of the action spectrum as given
//!   (`EpisodeLog::spectra`) from its first non-zero frequency on, its abscissa the bin
//!   frequencies in Hz and its bar widths the bin spacing in Hz (so bars tile the axis instead of
//!   rerun's default 1-unit width); an action dim's bars have its line's colour. The 0 Hz bin
//!   is left out: it is the actions' mean times the length (about 2500 in a velocity episode),
//!   which would set the scale and flatten the high frequencies that Sm measures, and Sm weighs
//!   it by 0 Hz, so it adds nothing to Sm.
//! - `world/episode_<k>/geom_<i>_<name>`: static shape in the geom's local frame, plus a
//!   `Transform3D` per control step (`step`/`sim_time`) from `geom_xpos`/`geom_xmat`.
//! - `world`: static `ViewCoordinates` (right-handed, Z up, as MuJoCo).
//!
//! The viewer layout (a blueprint, see [`blueprint`]) follows what was recorded: it is sent on
//! [`Recorder::flush`] (and when the recorder is dropped) whenever new kinds of entities were
//! logged since the last one, so an evaluation recording has no training tab.

pub mod blueprint;
pub mod geom;
pub mod read;

/// The rerun SDK this crate logs with (for callers that read recordings back).
pub use rerun;

pub use geom::{GeomFrame, GeomKind, GeomShape, geom_entity_name, geom_frame, geom_shapes, mat_to_quat_xyzw};

use anyhow::{Context, Result, bail};
use rerun::external::re_log_types::RecordingId;
use rerun::{
    BarChart, Color, RecordingStream, RecordingStreamBuilder, Scalars, SeriesLines, SpawnOptions, TimeColumn,
    Transform3D,
};
use std::collections::BTreeSet;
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
#[derive(Debug, Clone, Copy, Default)]
pub struct EpisodeLog<'a> {
    /// Evaluation episode number (the `<k>` of the entity paths).
    pub index: usize,
    /// Seconds per control step.
    pub control_dt: f64,
    /// `[step][dim]`, in the task's own units (what the environment was given).
    pub actions: &'a [Vec<f64>],
    /// Name of each action dim (MuJoCo actuator names, see [`actuator_names`]); empty, or an
    /// empty name, means `dim <j>`.
    pub action_names: &'a [String],
    /// One per control step.
    pub rewards: &'a [f64],
    /// `[dim][bin]` spectrum of the actions (what the smoothness metric uses), as given.
    pub spectra: &'a [Vec<f64>],
    /// Frequency of each bin, Hz, evenly spaced.
    pub frequencies_hz: &'a [f64],
    /// One per control step; empty for analytic tasks.
    pub frames: &'a [GeomFrame],
    /// Static shapes, indexed as the frames' `pos`/`mat`.
    pub geoms: &'a [GeomShape],
}

/// Line (and bar) colours of the dims of one action group, in order (matplotlib's tab10).
pub const PALETTE: [[u8; 3]; 6] =
    [[31, 119, 180], [255, 127, 14], [44, 160, 44], [214, 39, 40], [148, 103, 189], [140, 86, 75]];

/// The colour of action dim `j` (its place in its group of [`blueprint::action_groups`]).
pub fn dim_color(j: usize, dims: usize) -> Color {
    let g = blueprint::action_groups(dims).into_iter().find(|r| r.contains(&j)).map_or(0, |r| j - r.start);
    let [r, gr, b] = PALETTE[g % PALETTE.len()];
    Color::from_rgb(r, gr, b)
}

/// The width of each spectrum bin: the spacing of the (evenly spaced) bin frequencies, or for a
/// single bin the spacing of an FFT over `steps` samples `control_dt` apart.
pub fn bin_widths(frequencies_hz: &[f64], steps: usize, control_dt: f64) -> Vec<f64> {
    let spacing = match frequencies_hz {
        [a, b, ..] => b - a,
        _ if steps > 0 && control_dt > 0.0 => 1.0 / (steps as f64 * control_dt),
        _ => 1.0,
    };
    vec![spacing; frequencies_hz.len()]
}

/// The first bin the spectrum views show: the first of non-zero frequency (see the module doc).
pub fn first_nonzero_bin(frequencies_hz: &[f64]) -> usize {
    frequencies_hz.iter().position(|&f| f > 0.0).unwrap_or(frequencies_hz.len())
}

/// The names of `model`'s actuators, in actuator order (unnamed ones empty).
pub fn actuator_names(model: &mujoco_rs::prelude::MjModel) -> Vec<String> {
    (0..model.actuator_trntype().len())
        .map(|i| model.id_to_name(mujoco_rs::prelude::MjtObjBase::mjOBJ_ACTUATOR, i).unwrap_or_default().to_owned())
        .collect()
}

/// A rerun recording (file or viewer) with the workbench's entity layout.
pub struct Recorder {
    rec: RecordingStream,
    /// `train/<name>` entities whose static `SeriesLines` has been logged.
    styled: Mutex<BTreeSet<String>>,
    layout: Mutex<LayoutState>,
}

/// What the recording holds (for its blueprint) and what the last blueprint sent showed.
struct LayoutState {
    id: RecordingId,
    episodes: Vec<blueprint::EpisodeContents>,
    sent: Option<blueprint::Contents>,
}

impl Recorder {
    fn builder(app: &str) -> Result<RecordingStreamBuilder> {
        let id =
            rerun::ApplicationId::try_new(app).map_err(|e| anyhow::anyhow!("rerun application id {app:?}: {e}"))?;
        // Explicitly asked for, so the `RERUN` environment variable does not switch it off.
        // No blueprint yet: it depends on what gets logged (see `send_layout`).
        Ok(RecordingStreamBuilder::new(id).enabled(true))
    }

    fn new(rec: RecordingStream) -> Result<Self> {
        rec.log_static("world", &rerun::ViewCoordinates::RIGHT_HAND_Z_UP())?;
        let layout = LayoutState { id: RecordingId::random(), episodes: Vec::new(), sent: None };
        Ok(Self { rec, styled: Mutex::new(BTreeSet::new()), layout: Mutex::new(layout) })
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
        let labels: Vec<String> = (0..dims)
            .map(|j| match ep.action_names.get(j).filter(|n| !n.is_empty()) {
                Some(n) => format!("{j} {n}"),
                None => format!("dim {j}"),
            })
            .collect();
        for (j, label) in labels.iter().enumerate() {
            let path = format!("eval/episode_{k}/actions/dim_{j}");
            let style = SeriesLines::new().with_names([label.as_str()]).with_colors([dim_color(j, dims)]);
            self.rec.log_static(path.as_str(), &style)?;
            let values: Vec<f64> = ep.actions.iter().map(|a| a[j]).collect();
            self.rec.send_columns(path, steps(values.len()), Scalars::new(values).columns_of_unit_batches()?)?;
        }
        if !ep.rewards.is_empty() {
            let path = format!("eval/episode_{k}/reward");
            self.rec.log_static(path.as_str(), &SeriesLines::new().with_names(["reward"]))?;
            self.rec.send_columns(
                path,
                steps(ep.rewards.len()),
                Scalars::new(ep.rewards.iter().copied()).columns_of_unit_batches()?,
            )?;
        }

        let widths = bin_widths(ep.frequencies_hz, ep.actions.len(), ep.control_dt);
        let first = first_nonzero_bin(ep.frequencies_hz);
        for (j, amp) in ep.spectra.iter().enumerate() {
            self.rec.log_static(
                format!("eval/episode_{k}/spectrum/dim_{j}"),
                &BarChart::new(&amp[first..])
                    .with_abscissa(&ep.frequencies_hz[first..])
                    .with_widths(widths[first..].iter().map(|&w| w as f32))
                    .with_color(dim_color(j, ep.spectra.len())),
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

        let contents = blueprint::EpisodeContents {
            index: k,
            action_bounds: (0..dims).map(|j| blueprint::bounds(ep.actions.iter().map(|a| a[j]))).collect(),
            action_labels: labels,
            reward: (!ep.rewards.is_empty()).then(|| blueprint::bounds(ep.rewards.iter().copied())),
            spectra: ep.spectra.len(),
            focus: focus(ep),
        };
        let mut layout = self.layout.lock().expect("viz layout poisoned");
        layout.episodes.retain(|e| e.index != k);
        layout.episodes.push(contents);
        layout.episodes.sort_by_key(|e| e.index);
        Ok(())
    }

    /// What the recording holds so far, as its layout sees it.
    pub fn contents(&self) -> blueprint::Contents {
        let training = self.styled.lock().expect("viz style set poisoned").iter().cloned().collect();
        let episodes = self.layout.lock().expect("viz layout poisoned").episodes.clone();
        blueprint::Contents { training, episodes }
    }

    /// Send the layout for what was logged, unless the last one sent already shows it.
    fn send_layout(&self) -> Result<()> {
        let contents = self.contents();
        let id = {
            let layout = self.layout.lock().expect("viz layout poisoned");
            if layout.sent.as_ref() == Some(&contents) {
                return Ok(());
            }
            layout.id.clone()
        };
        // Outside the lock: rerun must not be called with a mutex held.
        blueprint::send(&self.rec, &id, &contents)?;
        self.layout.lock().expect("viz layout poisoned").sent = Some(contents);
        Ok(())
    }

    /// Send the layout for what was logged so far (if it changed), then block until everything
    /// reached the sink (written to the file / sent).
    pub fn flush(&self) -> Result<()> {
        self.send_layout()?;
        self.rec.flush_blocking().context("flushing the rerun recording")?;
        Ok(())
    }
}

impl Drop for Recorder {
    /// A recording that was never flushed still gets its layout (the stream flushes on drop).
    fn drop(&mut self) {
        if let Err(e) = self.send_layout() {
            eprintln!("viz: could not send the rerun layout: {e:#}");
        }
    }
}

/// The 3D eye of an episode with geometry: on its first solid geom (the robot's root body in
/// MuJoCo's models: Ant's torso), from a distance fitting the spread of the solid geoms at the
/// first step. Planes and height fields (the floor) are left out.
fn focus(ep: &EpisodeLog) -> Option<blueprint::Focus> {
    let first = ep.frames.first()?;
    let solid: Vec<usize> =
        (0..ep.geoms.len()).filter(|&i| !matches!(ep.geoms[i].kind, GeomKind::Plane | GeomKind::HeightField)).collect();
    let &root = solid.first()?;
    let at = first.pos[root];
    let radius = solid
        .iter()
        .map(|&i| {
            let d = (0..3).map(|a| (first.pos[i][a] - at[a]).powi(2)).sum::<f64>().sqrt();
            d + ep.geoms[i].size.iter().copied().fold(0.0, f64::max)
        })
        .fold(0.0, f64::max);
    Some(blueprint::Focus::around(at.map(|v| v as f32), radius as f32))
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
