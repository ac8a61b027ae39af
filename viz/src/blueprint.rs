//! The viewer layout sent with every recording, built from what the recording holds.
//!
//! Rerun's Rust blueprint builder (0.36) cannot set view properties (the 3D eye, plot legends)
//! and gives its views random ids, so this module logs the blueprint archetypes itself, with ids
//! derived from each node's place in the layout: sending an updated layout (say after more
//! episodes were logged) overwrites the same containers and views in the same blueprint store.
//!
//! The layout ([`layout`]):
//! - a tab `training` (only when training scalars were logged): one time-series view per metric
//!   (the last part of the `train/...` name), so a loss and a return get their own y axes;
//! - a tab `episode <k>` per evaluation episode: the 3D world of that episode alone, the eye on
//!   its robot; its reward; one time-series view per group of at most [`MAX_GROUP`] action dims;
//!   and one bar-chart view of the spectra of each group.
//!
//! The time panel is set to `iteration` when training was logged (the training tab is shown
//! first), else to `sim_time`, so the episode plots' x axis is simulated seconds.

use anyhow::{Context, Result};
use rerun::external::re_log_types::{BlueprintActivationCommand, RecordingId};
use rerun::external::re_sdk_types::blueprint::archetypes::{
    ContainerBlueprint, EyeControls3D, PanelBlueprint, PlotLegend, ScalarAxis, TimePanelBlueprint, ViewBlueprint,
    ViewContents, ViewportBlueprint,
};
use rerun::external::re_sdk_types::blueprint::components::{
    ActiveTab, AutoLayout, AutoViews, ColumnShare, ContainerKind, Corner2D, Eye3DKind, IncludedContent, PanelState,
    QueryExpression, RootContainer, RowShare, TimelineName, ViewClass,
};
use rerun::{AsComponents, RecordingStream, RecordingStreamBuilder};
use std::collections::BTreeMap;
use std::ops::Range;

/// Most action dims drawn in one plot.
pub const MAX_GROUP: usize = 4;

/// What a recording holds, as far as its layout depends on it.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Contents {
    /// Names of the `train/<name>` scalars, sorted.
    pub training: Vec<String>,
    /// The evaluation episodes, by index.
    pub episodes: Vec<EpisodeContents>,
}

/// One evaluation episode's entities.
#[derive(Debug, Clone, PartialEq)]
pub struct EpisodeContents {
    pub index: usize,
    /// One label per action dim (the actuator name, or `dim <j>`).
    pub action_labels: Vec<String>,
    /// `[min, max]` of each action dim over the episode (finite values; `[0, 0]` if none).
    pub action_bounds: Vec<[f64; 2]>,
    /// `[min, max]` of the reward, if it was logged.
    pub reward: Option<[f64; 2]>,
    /// Number of `spectrum/dim_<j>` bar charts.
    pub spectra: usize,
    /// Where the 3D eye looks, if the episode has geometry.
    pub focus: Option<Focus>,
}

/// The 3D view's eye: at `position`, looking at (and orbiting) `target`, the robot at the
/// episode's start, in world coordinates.
///
/// The eye does not track the robot: rerun 0.36's `tracking_entity` zooms onto the tracked
/// entity's own bounds (a torso filling the view), and there is no entity spanning the robot
/// without the floor. A robot that walks off can be followed by double-clicking it.
#[derive(Debug, Clone, PartialEq)]
pub struct Focus {
    pub target: [f32; 3],
    pub position: [f32; 3],
}

impl Focus {
    /// Look at `target` from the front-left, a little above, from a distance fitting a robot of
    /// `radius` metres (about 3.5 radii away).
    pub fn around(target: [f32; 3], radius: f32) -> Self {
        let r = radius.max(0.25);
        let offset = [1.6 * r, -2.8 * r, 1.4 * r];
        let position = [target[0] + offset[0], target[1] + offset[1], target[2] + offset[2]];
        Self { target, position }
    }
}

/// Consecutive dims in balanced groups of at most [`MAX_GROUP`] (8 dims: 2 × 4, 6: 2 × 3).
pub fn action_groups(dims: usize) -> Vec<Range<usize>> {
    if dims == 0 {
        return Vec::new();
    }
    let n = dims.div_ceil(MAX_GROUP);
    let (base, extra) = (dims / n, dims % n);
    let mut start = 0;
    (0..n)
        .map(|g| {
            let len = base + usize::from(g < extra);
            start += len;
            start - len..start
        })
        .collect()
}

/// A container or a view of the layout.
pub enum Node {
    Container(Container),
    View(View),
}

pub struct Container {
    pub kind: ContainerKind,
    pub name: String,
    pub children: Vec<Node>,
    /// Column shares (horizontal) or row shares (vertical), one per child.
    pub shares: Vec<f32>,
    /// The tab shown first (tabs only), an index into `children`.
    pub active: Option<usize>,
}

pub struct View {
    /// Rerun's view class: `3D`, `TimeSeries`, `BarChart`.
    pub class: &'static str,
    pub name: String,
    pub origin: String,
    /// Entity-path query expressions (exact paths, or a trailing `/**`).
    pub contents: Vec<String>,
    /// View properties by archetype name (`EyeControls3D`, `PlotLegend`).
    pub properties: Vec<(&'static str, Box<dyn AsComponents>)>,
}

impl Node {
    fn container(kind: ContainerKind, name: impl Into<String>, children: Vec<Node>) -> Self {
        Self::Container(Container { kind, name: name.into(), children, shares: Vec::new(), active: None })
    }

    fn with_shares(mut self, s: Vec<f32>) -> Self {
        if let Self::Container(c) = &mut self {
            c.shares = s;
        }
        self
    }
}

/// `[min, max]` of the finite values (`[0, 0]` if none).
pub fn bounds(values: impl IntoIterator<Item = f64>) -> [f64; 2] {
    let [lo, hi] = values
        .into_iter()
        .filter(|v| v.is_finite())
        .fold([f64::INFINITY, f64::NEG_INFINITY], |[lo, hi], v| [lo.min(v), hi.max(v)]);
    if lo <= hi { [lo, hi] } else { [0.0, 0.0] }
}

/// The y range of a plot spanning `[lo, hi]` with a legend of `legend_rows` series: the data
/// below, and above it room for the legend in the upper right corner (about a row per series),
/// so the legend does not cover the data.
pub fn y_range([lo, hi]: [f64; 2], legend_rows: usize) -> [f64; 2] {
    let span = if hi > lo { hi - lo } else { hi.abs().max(1.0) * 0.1 };
    let top = if legend_rows == 0 { 0.05 } else { 0.25 + 0.12 * legend_rows as f64 };
    [lo - 0.05 * span, hi + span * top]
}

/// A legend in the upper right corner, for plots of several series; a single series is named
/// by the plot's title (a legend would only repeat it over the data).
fn legend(series: usize) -> PlotLegend {
    PlotLegend::new().with_corner(Corner2D::RightTop).with_visible(series > 1)
}

/// A time-series plot of its `contents` series spanning `bounds`, a legend above the data.
fn time_plot(name: String, origin: String, contents: Vec<String>, bounds: [f64; 2]) -> Node {
    let n = contents.len();
    let legend = legend(n);
    let axis = ScalarAxis::new().with_range(y_range(bounds, if n > 1 { n } else { 0 }));
    let properties: Vec<(&'static str, Box<dyn AsComponents>)> =
        vec![("PlotLegend", Box::new(legend)), ("ScalarAxis", Box::new(axis))];
    Node::View(View { class: "TimeSeries", name, origin, contents, properties })
}

/// A training metric's plot (its range unknown when the layout is sent), legend in a corner.
fn training_plot(name: String, contents: Vec<String>) -> Node {
    let properties: Vec<(&'static str, Box<dyn AsComponents>)> = vec![("PlotLegend", Box::new(legend(contents.len())))];
    Node::View(View { class: "TimeSeries", name, origin: "/train".into(), contents, properties })
}

/// Spectra of a group of action dims: bars in the colours of the group's action lines, so no
/// legend (it would only repeat the entity paths over the bars).
fn spectrum_plot(name: String, origin: String, contents: Vec<String>) -> Node {
    let properties: Vec<(&'static str, Box<dyn AsComponents>)> =
        vec![("PlotLegend", Box::new(PlotLegend::new().with_visible(false)))];
    Node::View(View { class: "BarChart", name, origin, contents, properties })
}

/// The timeline the time panel starts on.
pub fn timeline(c: &Contents) -> &'static str {
    if c.training.is_empty() { crate::TIMELINE_SIM_TIME } else { crate::TIMELINE_ITERATION }
}

/// The layout of a recording holding `c`; `None` when it holds nothing.
pub fn layout(c: &Contents) -> Option<Node> {
    let mut tabs = Vec::new();
    if !c.training.is_empty() {
        tabs.push(training_tab(&c.training));
    }
    tabs.extend(c.episodes.iter().map(episode_tab));
    if tabs.is_empty() {
        return None;
    }
    Some(Node::Container(Container {
        kind: ContainerKind::Tabs,
        name: "workbench".into(),
        children: tabs,
        shares: Vec::new(),
        active: Some(0),
    }))
}

fn training_tab(names: &[String]) -> Node {
    // One plot per metric; a sweep's `<cell>/<metric>` series share their metric's plot.
    let mut by_metric: BTreeMap<&str, Vec<String>> = BTreeMap::new();
    for n in names {
        let metric = n.rsplit('/').next().unwrap_or(n);
        by_metric.entry(metric).or_default().push(format!("/train/{n}"));
    }
    let views =
        by_metric.into_iter().map(|(metric, paths)| training_plot(format!("{metric} (x: iteration)"), paths)).collect();
    Node::container(ContainerKind::Grid, "training", views)
}

fn episode_tab(ep: &EpisodeContents) -> Node {
    let k = ep.index;
    let eval = format!("/eval/episode_{k}");
    let groups = action_groups(ep.action_labels.len());
    // The series' names (actuators) are in the legends; titles say what the axes are.
    let label = |r: &Range<usize>| {
        if r.len() == 1 { format!("action {}", r.start) } else { format!("actions {}–{}", r.start, r.end - 1) }
    };
    let actions: Vec<Node> = groups
        .iter()
        .map(|r| {
            let paths = r.clone().map(|j| format!("{eval}/actions/dim_{j}")).collect();
            let b = bounds(ep.action_bounds.get(r.clone()).unwrap_or_default().iter().flatten().copied());
            time_plot(format!("{} vs sim_time (s)", label(r)), format!("{eval}/actions"), paths, b)
        })
        .collect();
    let spectra: Vec<Node> = groups
        .iter()
        .filter(|r| r.end <= ep.spectra)
        .map(|r| {
            let paths = r.clone().map(|j| format!("{eval}/spectrum/dim_{j}")).collect();
            spectrum_plot(
                format!("|FFT| of {} vs frequency (Hz), 0 Hz (the mean) left out", label(r)),
                format!("{eval}/spectrum"),
                paths,
            )
        })
        .collect();
    let reward = ep.reward.map(|b| {
        let path = format!("{eval}/reward");
        time_plot("reward vs sim_time (s)".into(), path.clone(), vec![path], b)
    });

    let mut columns = Vec::new();
    match &ep.focus {
        Some(f) => {
            let eye = EyeControls3D::new()
                .with_kind(Eye3DKind::Orbital)
                .with_position(f.position)
                .with_look_target(f.target)
                .with_eye_up([0.0, 0.0, 1.0]);
            let world = Node::View(View {
                class: "3D",
                name: format!("episode {k}: world"),
                origin: "/world".into(),
                contents: vec![format!("/world/episode_{k}/**")],
                properties: vec![("EyeControls3D", Box::new(eye))],
            });
            let left = match reward {
                Some(r) => Node::container(ContainerKind::Vertical, "", vec![world, r]).with_shares(vec![3.0, 1.0]),
                None => world,
            };
            columns.push(left);
            if !actions.is_empty() {
                columns.push(Node::container(ContainerKind::Vertical, "", actions));
            }
        }
        None => {
            let mut plots = actions;
            plots.extend(reward);
            if !plots.is_empty() {
                columns.push(Node::container(ContainerKind::Vertical, "", plots));
            }
        }
    }
    if !spectra.is_empty() {
        columns.push(Node::container(ContainerKind::Vertical, "", spectra));
    }
    Node::container(ContainerKind::Horizontal, format!("episode {k}"), columns)
}

/// A stable UUID for the node at `key` (FNV-1a, 128 bit), as RFC 4122 v4 bits.
fn uuid(key: &str) -> [u8; 16] {
    let mut h: u128 = 0x6c62_272e_07bb_0142_62b8_2175_6295_c58d;
    for b in "viz-blueprint/".bytes().chain(key.bytes()) {
        h ^= u128::from(b);
        h = h.wrapping_mul(0x0000_0000_0100_0000_0000_0000_0000_013b);
    }
    let mut bytes = h.to_be_bytes();
    bytes[6] = (bytes[6] & 0x0f) | 0x40;
    bytes[8] = (bytes[8] & 0x3f) | 0x80;
    bytes
}

fn uuid_text(b: &[u8; 16]) -> String {
    let hex: String = b.iter().map(|x| format!("{x:02x}")).collect();
    format!("{}-{}-{}-{}-{}", &hex[0..8], &hex[8..12], &hex[12..16], &hex[16..20], &hex[20..32])
}

/// Log `node` (keyed `key`) and everything below it; returns its blueprint path.
fn log_node(bp: &RecordingStream, node: &Node, key: &str) -> Result<String> {
    let id = uuid_text(&uuid(key));
    match node {
        Node::View(v) => {
            let path = format!("view/{id}");
            let queries = v.contents.iter().map(|q| QueryExpression(q.clone().into()));
            bp.log(format!("{path}/ViewContents"), &ViewContents::new(queries))?;
            bp.log(
                path.as_str(),
                &ViewBlueprint::new(ViewClass(v.class.into()))
                    .with_display_name(v.name.as_str())
                    .with_space_origin(v.origin.as_str()),
            )?;
            for (name, arch) in &v.properties {
                bp.log(format!("{path}/{name}"), arch.as_ref())?;
            }
            Ok(path)
        }
        Node::Container(c) => {
            let children = c
                .children
                .iter()
                .enumerate()
                .map(|(i, child)| log_node(bp, child, &format!("{key}/{i}")))
                .collect::<Result<Vec<_>>>()?;
            let mut arch = ContainerBlueprint::new(c.kind)
                .with_display_name(c.name.as_str())
                .with_contents(children.iter().map(|p| IncludedContent(p.as_str().into())));
            if !c.shares.is_empty() {
                arch = match c.kind {
                    ContainerKind::Vertical => arch.with_row_shares(c.shares.iter().map(|&s| RowShare(s.into()))),
                    _ => arch.with_col_shares(c.shares.iter().map(|&s| ColumnShare(s.into()))),
                };
            }
            if let Some(tab) = c.active.and_then(|i| children.get(i)) {
                arch = arch.with_active_tab(ActiveTab(tab.as_str().into()));
            }
            let path = format!("container/{id}");
            bp.log(path.as_str(), &arch)?;
            Ok(path)
        }
    }
}

/// Send the layout of `c` into `rec` as blueprint `blueprint_id`, made the active and default
/// layout of the application (a later send with the same id updates it). Nothing is sent for
/// an empty recording.
pub fn send(rec: &RecordingStream, blueprint_id: &RecordingId, c: &Contents) -> Result<()> {
    let Some(root) = layout(c) else { return Ok(()) };
    let app = rec.store_info().context("the recording has no store info")?.application_id().clone();
    let (bp, storage) =
        RecordingStreamBuilder::new(app).enabled(true).recording_id(blueprint_id.clone()).blueprint().memory()?;
    bp.set_time_sequence("blueprint", 0);
    let root_path = log_node(&bp, &root, "root")?;
    let root_id = uuid("root");
    debug_assert!(root_path.ends_with(&uuid_text(&root_id)));
    bp.log(
        "viewport",
        &ViewportBlueprint::new()
            .with_root_container(RootContainer(rerun::datatypes::Uuid { bytes: root_id }))
            .with_auto_layout(AutoLayout(false.into()))
            .with_auto_views(AutoViews(false.into())),
    )?;
    // Room for the views: the time panel shows only its slider and the selection panel is
    // folded away (both open with a click); the blueprint panel stays, to find things.
    let time_panel = TimePanelBlueprint::new().with_timeline(TimelineName(timeline(c).into()));
    bp.log("time_panel", &time_panel.with_state(PanelState::Collapsed))?;
    bp.log("selection_panel", &PanelBlueprint::new().with_state(PanelState::Collapsed))?;
    bp.flush_blocking().context("flushing the blueprint")?;
    let msgs = storage.take();
    let store = msgs.first().map(|m| m.store_id().clone()).context("an empty blueprint")?;
    rec.send_blueprint(msgs, BlueprintActivationCommand { blueprint_id: store, make_active: true, make_default: true });
    Ok(())
}
