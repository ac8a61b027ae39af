//! The default viewer layout written with every recording.

use rerun::blueprint::{BarChartView, Blueprint, Grid, Spatial3DView, TimeSeriesView};

/// A 2×2 grid: the 3D world, the evaluation time series, the action spectra, training.
///
/// Rerun's entity filters only take a trailing `/**`, so the evaluation view is `/eval/**`
/// (actions and rewards of every episode), not `/eval/*/actions`; the bar-chart view over
/// `/eval/**` shows only the spectra, the one bar-chart entity kind there.
pub fn default_blueprint() -> Blueprint {
    Blueprint::new(Grid::new([
        Spatial3DView::new("world").with_origin("/world").into(),
        TimeSeriesView::new("evaluation: actions and reward").with_origin("/eval").into(),
        BarChartView::new("action spectra").with_origin("/eval").into(),
        TimeSeriesView::new("training").with_origin("/train").into(),
    ]))
}
