//! Figures of a sweep, written as PNG and SVG under `DIR/plots/`: training curves, return
//! against Sm, bar charts of Sm and of return, and the action spectrum of a representative
//! evaluation episode per method. Each figure is drawn by one function generic over the
//! plotters backend, called once per output format.
//!
//! PNG text is rasterised with DejaVu Sans read at run time; without that file only the SVGs
//! are written (their text is rendered by the viewer) and a warning is printed once.

use crate::report::{CellResult, Report, Row, Stat};
use crate::smoothness::Convention;
use anyhow::{Context, Result, bail};
use plotters::chart::MeshStyle;
use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::collections::BTreeMap;
use std::ops::Range;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

const FONT_FILE: &str = "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf";
const FAMILY: &str = "sans-serif";
const SIZE: (u32, u32) = (1000, 600);

/// One colour per method: `bench::PAPER_METHODS` in order, then other methods alphabetically.
const PALETTE: [RGBColor; 12] = [
    RGBColor(0x1f, 0x77, 0xb4),
    RGBColor(0xff, 0x7f, 0x0e),
    RGBColor(0x2c, 0xa0, 0x2c),
    RGBColor(0xd6, 0x27, 0x28),
    RGBColor(0x94, 0x67, 0xbd),
    RGBColor(0x8c, 0x56, 0x4b),
    RGBColor(0xe3, 0x77, 0xc2),
    RGBColor(0x7f, 0x7f, 0x7f),
    RGBColor(0xbc, 0xbd, 0x22),
    RGBColor(0x17, 0xbe, 0xcf),
    RGBColor(0x39, 0x3b, 0x79),
    RGBColor(0x00, 0x00, 0x00),
];

/// Write every figure for every task into `dir/plots/` and return the files written.
///
/// Per task: `curves_<task>`, `scatter_<task>`, `bars_sm_<task>`, `bars_return_<task>`,
/// `spectrum_<task>`, where the paper has the task `paper_<task>` (ours beside the paper's),
/// and for a sweep with a grid `pareto_<task>` (the fronts), each as `.png` and `.svg` (SVG
/// only when the font file is missing).
/// A cell whose metrics or model cannot be read is left out of its figure with a warning.
pub fn write_all(dir: &Path, report: &Report, cells: &[CellResult]) -> Result<Vec<PathBuf>> {
    let out = dir.join("plots");
    std::fs::create_dir_all(&out).with_context(|| format!("cannot create {}", out.display()))?;
    // Fronts are coloured by their family (a filter's rows share one colour).
    let families: Vec<String> = report.rows.iter().map(|r| crate::pareto::family(&r.method)).collect();
    let theme = Theme::new(
        report
            .rows
            .iter()
            .map(|r| r.method.as_str())
            .chain(cells.iter().map(|c| c.method.as_str()))
            .chain(families.iter().map(String::as_str)),
    );
    let png = font_registered();
    let mut tasks: Vec<&str> =
        report.rows.iter().map(|r| r.task.as_str()).chain(cells.iter().map(|c| c.task.as_str())).collect();
    tasks.sort_unstable();
    tasks.dedup();
    let kept = kept_spectra(&out);
    let mut drawn = Vec::new();
    let mut written = Vec::new();
    for task in tasks {
        // A row whose mean is not finite (e.g. no episode entered Sm) is left out where it would be drawn.
        let rows_with = |ok: &dyn Fn(&Row) -> bool| -> Vec<&Row> {
            report.rows.iter().filter(|r| r.task == task && ok(r)).collect()
        };
        let both = rows_with(&|r| r.sm.mean.is_finite() && r.ret.mean.is_finite());
        let (sm, ret) = (rows_with(&|r| r.sm.mean.is_finite()), rows_with(&|r| r.ret.mean.is_finite()));
        let with_paper = rows_with(&|r| r.paper.is_some() && r.ret.mean.is_finite());
        let deployed = rows_with(&|r| r.deploy_sm.is_some() && r.ret.mean.is_finite());
        let curves = training_curves(task, cells);
        let spectra = representative_spectra(task, cells, report.sm_convention, &kept);
        let fronts: Vec<&crate::pareto::Front> = report.fronts.iter().filter(|f| f.task == task).collect();
        let figures = [
            (format!("pareto_{task}"), Figure::Pareto(&both, &fronts), !fronts.is_empty() && !both.is_empty()),
            (format!("curves_{task}"), Figure::Curves(&curves), !curves.is_empty()),
            (format!("scatter_{task}"), Figure::Scatter(&both), !both.is_empty()),
            (format!("bars_sm_{task}"), Figure::Bars(&sm, Metric::Sm), !sm.is_empty()),
            (format!("bars_return_{task}"), Figure::Bars(&ret, Metric::Return), !ret.is_empty()),
            (format!("spectrum_{task}"), Figure::Spectrum(&spectra), !spectra.is_empty()),
            (format!("paper_{task}"), Figure::Paper(&with_paper), !with_paper.is_empty()),
            (format!("deploy_{task}"), Figure::Deploy(&deployed), !deployed.is_empty()),
        ];
        for (name, figure, has_data) in &figures {
            if *has_data {
                written.extend(render(&out, name, task, figure, &theme, png)?);
            }
        }
        drawn.extend(spectra);
    }
    // Kept spectra of cells still here but not drawn now (another seed is the representative)
    // stay kept: that seed may be drawn again on a machine without its weights.
    let still_here = |s: &Spectrum| {
        cells.iter().any(|c| {
            let hash = |file| crate::manifest::recorded_hash(&c.dir, file);
            hash(crate::files::MODEL).as_ref() == Some(&s.model_sha256)
                && hash(crate::files::CONFIG).as_ref() == Some(&s.config_sha256)
        })
    };
    let undrawn: Vec<Spectrum> = kept
        .into_iter()
        .filter(|k| !drawn.iter().any(|d: &Spectrum| d.model_sha256 == k.model_sha256) && still_here(k))
        .collect();
    drawn.extend(undrawn);
    if !drawn.is_empty() {
        let path = out.join(SPECTRA);
        crate::files::write_atomic(&path, serde_json::to_string_pretty(&drawn)?.as_bytes())?;
        written.push(path);
    }
    Ok(written)
}

/// Register DejaVu Sans as "sans-serif" once; false (after one warning) when it is unavailable.
fn font_registered() -> bool {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    *REGISTERED.get_or_init(|| {
        let result = std::fs::read(FONT_FILE).map_err(|e| e.to_string()).and_then(|bytes| {
            // plotters keeps fonts for the life of the process; one leaked copy is that.
            let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
            plotters::style::register_font(FAMILY, FontStyle::Normal, bytes).map_err(|_| "not a usable font".into())
        });
        if let Err(e) = &result {
            eprintln!(
                "warning: cannot load {FONT_FILE} ({e}); writing SVG plots only (install fonts-dejavu-core for PNGs)"
            );
        }
        result.is_ok()
    })
}

/// Colours per method and the font family text is drawn in.
struct Theme {
    family: &'static str,
    colours: BTreeMap<String, RGBColor>,
}

impl Theme {
    fn new<'a>(methods: impl Iterator<Item = &'a str>) -> Self {
        let paper = crate::bench::PAPER_METHODS;
        let mut others: Vec<&str> = methods.filter(|m| !paper.contains(m)).collect();
        others.sort_unstable();
        others.dedup();
        let colours = paper
            .iter()
            .chain(others.iter())
            .enumerate()
            .map(|(i, m)| (m.to_string(), PALETTE[i % PALETTE.len()]))
            .collect();
        Self { family: FAMILY, colours }
    }

    fn colour(&self, method: &str) -> RGBColor {
        self.colours.get(method).copied().unwrap_or(BLACK)
    }

    fn font(&self, size: u32) -> TextStyle<'static> {
        (self.family, size).into_font().color(&BLACK)
    }
}

/// What one figure shows.
enum Figure<'a> {
    Curves(&'a [Curve]),
    Scatter(&'a [&'a Row]),
    Bars(&'a [&'a Row], Metric),
    Spectrum(&'a [Spectrum]),
    Paper(&'a [&'a Row]),
    Deploy(&'a [&'a Row]),
    /// Every grid point of the task, and its fronts (per method, then `all`).
    Pareto(&'a [&'a Row], &'a [&'a crate::pareto::Front]),
}

#[derive(Clone, Copy)]
enum Metric {
    Sm,
    Return,
}

impl Metric {
    fn of(self, row: &Row) -> &Stat {
        match self {
            Metric::Sm => &row.sm,
            Metric::Return => &row.ret,
        }
    }

    fn axis(self) -> &'static str {
        match self {
            Metric::Sm => "Sm (dimensionless, lower = smoother)",
            Metric::Return => "evaluation return (sum of rewards per episode)",
        }
    }
}

impl Figure<'_> {
    fn draw<DB: DrawingBackend>(&self, root: DrawingArea<DB, Shift>, task: &str, theme: &Theme) -> Result<()>
    where
        DB::ErrorType: 'static,
    {
        match self {
            Figure::Curves(curves) => draw_curves(&root, task, curves, theme)?,
            Figure::Scatter(rows) => draw_scatter(&root, task, rows, theme)?,
            Figure::Bars(rows, metric) => draw_bars(&root, task, rows, *metric, theme)?,
            Figure::Spectrum(spectra) => draw_spectrum(&root, task, spectra, theme)?,
            Figure::Paper(rows) => draw_against_paper(&root, task, rows, theme)?,
            Figure::Deploy(rows) => draw_deployment(&root, task, rows, theme)?,
            Figure::Pareto(rows, fronts) => draw_pareto(&root, task, rows, fronts, theme)?,
        }
        root.present()?;
        Ok(())
    }
}

/// Draw `figure` to `out/name.png` (when `png`) and `out/name.svg`; return the paths.
fn render(out: &Path, name: &str, task: &str, figure: &Figure, theme: &Theme, png: bool) -> Result<Vec<PathBuf>> {
    let mut written = Vec::new();
    if png {
        let path = out.join(format!("{name}.png"));
        figure
            .draw(BitMapBackend::new(&path, SIZE).into_drawing_area(), task, theme)
            .with_context(|| format!("cannot draw {}", path.display()))?;
        written.push(path);
    }
    let path = out.join(format!("{name}.svg"));
    figure
        .draw(SVGBackend::new(&path, SIZE).into_drawing_area(), task, theme)
        .with_context(|| format!("cannot draw {}", path.display()))?;
    written.push(path);
    Ok(written)
}

/// A white page with `title` across the top and, when `legend` has entries, a legend column
/// on the right; returns the area left for the chart. Text is placed without measuring it, so
/// SVGs can be drawn without a font file.
fn frame<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
    legend: &[(String, RGBColor)],
    theme: &Theme,
) -> Result<DrawingArea<DB, Shift>>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE)?;
    let (width, _) = root.dim_in_pixel();
    let centre_top = Pos::new(HPos::Center, VPos::Top);
    root.draw(&Text::new(title.to_string(), (width as i32 / 2, 12), theme.font(20).pos(centre_top)))?;
    let body = root.margin(40, 5, 5, 10);
    if legend.is_empty() {
        return Ok(body);
    }
    let longest = legend.iter().map(|(label, _)| label.chars().count()).max().unwrap_or(0);
    let legend_width = (longest * 9 + 45) as u32;
    let (chart, side) = body.split_horizontally(body.dim_in_pixel().0.saturating_sub(legend_width));
    let left_middle = Pos::new(HPos::Left, VPos::Center);
    for (i, (label, colour)) in legend.iter().enumerate() {
        let y = 25 + 24 * i as i32;
        side.draw(&Rectangle::new([(8, y - 6), (28, y + 6)], colour.filled()))?;
        side.draw(&Text::new(label.clone(), (36, y), theme.font(15).pos(left_middle)))?;
    }
    Ok(chart)
}

fn legend_of<'a>(methods: impl Iterator<Item = &'a str>, theme: &Theme) -> Vec<(String, RGBColor)> {
    methods.map(|m| (m.to_string(), theme.colour(m))).collect()
}

/// A linear chart on `area` with the shared margins and label areas.
fn linear_chart<'a, DB: DrawingBackend>(
    area: &'a DrawingArea<DB, Shift>,
    x: Range<f64>,
    y: Range<f64>,
    y_label_width: u32,
) -> Result<ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>>
where
    DB::ErrorType: 'static,
{
    Ok(ChartBuilder::on(area)
        .margin(15)
        .x_label_area_size(50)
        .y_label_area_size(y_label_width)
        .build_cartesian_2d(x, y)?)
}

/// The shared look of axes: tick and description fonts, axis descriptions.
fn styled<'m, 'a, 'b, X: Ranged, Y: Ranged, DB: DrawingBackend>(
    mesh: &'m mut MeshStyle<'a, 'b, X, Y, DB>,
    x_desc: &str,
    y_desc: &str,
    theme: &Theme,
) -> &'m mut MeshStyle<'a, 'b, X, Y, DB> {
    mesh.label_style(theme.font(14))
        .axis_desc_style(theme.font(16))
        .bold_line_style(BLACK.mix(0.15).stroke_width(1))
        .light_line_style(BLACK.mix(0.04).stroke_width(1))
        .x_desc(x_desc)
        .y_desc(y_desc)
}

/// `lo..hi` widened by 5 % each side (or by 1 when empty), so marks do not sit on the frame.
fn padded(lo: f64, hi: f64) -> Range<f64> {
    if !(lo.is_finite() && hi.is_finite()) {
        return 0.0..1.0;
    }
    let pad = if hi > lo { 0.05 * (hi - lo) } else { lo.abs().max(1.0) * 0.1 };
    lo - pad..hi + pad
}

fn bounds(values: impl Iterator<Item = f64>) -> (f64, f64) {
    values.filter(|v| v.is_finite()).fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| (lo.min(v), hi.max(v)))
}

/// Tick labels for an axis spanning `lo..hi`: as many decimals as a tenth of the span needs.
fn tick_format(lo: f64, hi: f64) -> impl Fn(&f64) -> String {
    let step = (hi - lo).abs() / 10.0;
    let digits = if step > 0.0 && step.is_finite() { (-step.log10().floor()).clamp(0.0, 8.0) as usize } else { 3 };
    move |v| {
        let text = format!("{v:.digits$}");
        if text.parse::<f64>() == Ok(0.0) { "0".into() } else { text }
    }
}

/// Mean ± `(sx, sy)` bars with end caps around `(x, y)`; a zero or non-finite sd draws nothing.
fn error_bars<DB: DrawingBackend>(
    chart: &mut ChartContext<DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>,
    (x, y): (f64, f64),
    (sx, sy): (f64, f64),
    colour: RGBColor,
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let style = colour.stroke_width(2);
    let cap = |at: (f64, f64), horizontal_bar: bool| {
        let ends = if horizontal_bar { [(0, -5), (0, 5)] } else { [(-5, 0), (5, 0)] };
        EmptyElement::at(at) + PathElement::new(ends.to_vec(), style)
    };
    if sx.is_finite() && sx > 0.0 {
        chart.draw_series([PathElement::new(vec![(x - sx, y), (x + sx, y)], style)])?;
        chart.draw_series([cap((x - sx, y), true), cap((x + sx, y), true)])?;
    }
    if sy.is_finite() && sy > 0.0 {
        chart.draw_series([PathElement::new(vec![(x, y - sy), (x, y + sy)], style)])?;
        chart.draw_series([cap((x, y - sy), false), cap((x, y + sy), false)])?;
    }
    Ok(())
}

// ---- training curves ----

/// A method's training return over its seeds: `(timesteps, mean, min, max)` per iteration.
struct Curve {
    method: String,
    seeds: usize,
    points: Vec<(f64, f64, f64, f64)>,
}

/// `iteration → (timesteps, ep_return_mean)` from a cell's metrics, skipping rows without a
/// finite return.
fn read_metrics(dir: &Path) -> Result<BTreeMap<i64, (f64, f64)>> {
    let rows = crate::report::metric_columns(dir, &["timesteps", "ep_return_mean"])?;
    Ok(rows.into_iter().map(|(i, v)| (i, (v[0], v[1]))).collect())
}

/// Per method (in report order), its seeds' curves aligned by iteration.
fn training_curves(task: &str, cells: &[CellResult]) -> Vec<Curve> {
    by_method(task, cells)
        .into_iter()
        .filter_map(|(method, cs)| {
            let mut at: BTreeMap<i64, Vec<(f64, f64)>> = BTreeMap::new();
            let mut seeds = 0;
            for c in cs {
                match read_metrics(&c.dir) {
                    Ok(rows) => {
                        seeds += 1;
                        rows.into_iter().for_each(|(i, p)| at.entry(i).or_default().push(p));
                    }
                    Err(e) => eprintln!("warning: training curve of {task}/{method}/s{} left out: {e:#}", c.seed),
                }
            }
            let points: Vec<_> = at
                .into_values()
                .map(|ps| {
                    let n = ps.len() as f64;
                    let (lo, hi) = bounds(ps.iter().map(|p| p.1));
                    (ps.iter().map(|p| p.0).sum::<f64>() / n, ps.iter().map(|p| p.1).sum::<f64>() / n, lo, hi)
                })
                .collect();
            (!points.is_empty()).then_some(Curve { method, seeds, points })
        })
        .collect()
}

/// The task's cells grouped by method, methods in the report's order.
fn by_method<'a>(task: &str, cells: &'a [CellResult]) -> Vec<(String, Vec<&'a CellResult>)> {
    let mut groups: BTreeMap<(usize, String), Vec<&CellResult>> = BTreeMap::new();
    for c in cells.iter().filter(|c| c.task == task) {
        let rank = crate::bench::PAPER_METHODS.iter().position(|p| *p == c.method).unwrap_or(usize::MAX);
        groups.entry((rank, c.method.clone())).or_default().push(c);
    }
    groups.into_iter().map(|((_, m), cs)| (m, cs)).collect()
}

fn draw_curves<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    task: &str,
    curves: &[Curve],
    theme: &Theme,
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let title = format!("{task}: training return (line = mean over seeds, band = min–max over seeds)");
    let legend: Vec<_> =
        curves.iter().map(|c| (format!("{} ({} seeds)", c.method, c.seeds), theme.colour(&c.method))).collect();
    let area = frame(root, &title, &legend, theme)?;
    let points = || curves.iter().flat_map(|c| c.points.iter());
    let (_, t_max) = bounds(points().map(|p| p.0));
    let (lo, hi) = bounds(points().flat_map(|p| [p.2, p.3]));
    let (x, y) = (0.0..t_max.max(1.0), padded(lo, hi));
    let (fx, fy) = (tick_format(x.start, x.end), tick_format(y.start, y.end));
    let mut chart = linear_chart(&area, x, y, 80)?;
    styled(&mut chart.configure_mesh(), "environment steps", "episode return (training episodes)", theme)
        .x_label_formatter(&fx)
        .y_label_formatter(&fy)
        .draw()?;
    for c in curves {
        let colour = theme.colour(&c.method);
        let band: Vec<(f64, f64)> =
            c.points.iter().map(|p| (p.0, p.3)).chain(c.points.iter().rev().map(|p| (p.0, p.2))).collect();
        chart.draw_series([Polygon::new(band, colour.mix(0.15).filled())])?;
        chart.draw_series(LineSeries::new(c.points.iter().map(|p| (p.0, p.1)), colour.stroke_width(2)))?;
    }
    Ok(())
}

// ---- return against Sm, bar charts ----

/// Axes of return against Sm on `area`, spanning every row's mean ± 1 sd, with the mesh drawn.
fn return_vs_sm_chart<'a, DB: DrawingBackend>(
    area: &'a DrawingArea<DB, Shift>,
    rows: &[&Row],
    theme: &Theme,
) -> Result<ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>>
where
    DB::ErrorType: 'static,
{
    let spread = |s: &Stat| if s.sd.is_finite() { s.sd } else { 0.0 };
    let (x_lo, x_hi) = bounds(rows.iter().flat_map(|r| [r.sm.mean - spread(&r.sm), r.sm.mean + spread(&r.sm)]));
    let (y_lo, y_hi) = bounds(rows.iter().flat_map(|r| [r.ret.mean - spread(&r.ret), r.ret.mean + spread(&r.ret)]));
    let (x, y) = (padded(x_lo, x_hi), padded(y_lo, y_hi));
    let (fx, fy) = (tick_format(x.start, x.end), tick_format(y.start, y.end));
    let mut chart = linear_chart(area, x, y, 80)?;
    styled(&mut chart.configure_mesh(), "Sm (lower = smoother)", "evaluation return", theme)
        .x_label_formatter(&fx)
        .y_label_formatter(&fy)
        .draw()?;
    Ok(chart)
}

fn draw_scatter<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    task: &str,
    rows: &[&Row],
    theme: &Theme,
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let title = format!("{task}: return vs Sm (mean over seeds, error bars = ±1 sd over seeds)");
    let area = frame(root, &title, &legend_of(rows.iter().map(|r| r.method.as_str()), theme), theme)?;
    let mut chart = return_vs_sm_chart(&area, rows, theme)?;
    for r in rows {
        error_bars(&mut chart, (r.sm.mean, r.ret.mean), (r.sm.sd, r.ret.sd), theme.colour(&r.method))?;
    }
    let pixels: Vec<_> = rows.iter().map(|r| chart.backend_coord(&(r.sm.mean, r.ret.mean))).collect();
    let offsets = label_offsets(&pixels, &rows.iter().map(|r| r.method.as_str()).collect::<Vec<_>>());
    for (r, offset) in rows.iter().zip(offsets) {
        let point = Circle::new((0, 0), 5, theme.colour(&r.method).filled());
        let label = Text::new(r.method.clone(), offset, theme.font(13));
        chart.draw_series([EmptyElement::at((r.sm.mean, r.ret.mean)) + point + label])?;
    }
    Ok(())
}

/// Every grid point (mean ± 1 sd over seeds, coloured by method), each method's front as a thin
/// line through its points, and the front over all methods as a thick black line; the points
/// of that front are labelled with their settings.
fn draw_pareto<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    task: &str,
    rows: &[&Row],
    fronts: &[&crate::pareto::Front],
    theme: &Theme,
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let title = format!("{task}: the smoothness–return trade-off (points: settings, mean ± 1 sd over seeds)");
    let mut families: Vec<String> = rows.iter().map(|r| crate::pareto::family(&r.method)).collect();
    families.dedup();
    let mut legend = legend_of(families.iter().map(String::as_str), theme);
    legend.push(("front over all methods".into(), BLACK));
    let area = frame(root, &title, &legend, theme)?;
    let mut chart = return_vs_sm_chart(&area, rows, theme)?;
    for r in rows {
        let colour = theme.colour(&crate::pareto::family(&r.method));
        error_bars(&mut chart, (r.sm.mean, r.ret.mean), (r.sm.sd, r.ret.sd), colour)?;
    }
    for f in fronts {
        let line: Vec<(f64, f64)> = f.points.iter().map(|p| (p.sm_mean, p.return_mean)).collect();
        let style = if f.method == "all" { BLACK.stroke_width(3) } else { theme.colour(&f.method).stroke_width(1) };
        chart.draw_series([PathElement::new(line, style)])?;
    }
    for r in rows {
        let point = Circle::new((r.sm.mean, r.ret.mean), 5, theme.colour(&crate::pareto::family(&r.method)).filled());
        chart.draw_series([point])?;
    }
    if let Some(all) = fronts.iter().find(|f| f.method == "all") {
        let labels: Vec<String> = all
            .points
            .iter()
            .map(|p| {
                let settings: Vec<String> =
                    p.settings.iter().map(|(k, v)| format!("{}={v}", k.rsplit('.').next().unwrap_or(k))).collect();
                if settings.is_empty() { p.method.clone() } else { format!("{} {}", p.method, settings.join(",")) }
            })
            .collect();
        let pixels: Vec<_> = all.points.iter().map(|p| chart.backend_coord(&(p.sm_mean, p.return_mean))).collect();
        let offsets = label_offsets(&pixels, &labels.iter().map(String::as_str).collect::<Vec<_>>());
        for ((p, label), offset) in all.points.iter().zip(labels).zip(offsets) {
            let text = Text::new(label, offset, theme.font(13));
            chart.draw_series([EmptyElement::at((p.sm_mean, p.return_mean)) + text])?;
        }
    }
    Ok(())
}

/// Pixel offsets (of a label's top-left corner from its point) chosen greedily so that labels
/// overlap neither each other nor the points; the first candidate when every one collides.
fn label_offsets(points: &[(i32, i32)], labels: &[&str]) -> Vec<(i32, i32)> {
    const CHAR_WIDTH: i32 = 8;
    const HEIGHT: i32 = 14;
    let overlaps = |a: &[i32; 4], b: &[i32; 4]| a[0] < b[2] && b[0] < a[2] && a[1] < b[3] && b[1] < a[3];
    let mut taken: Vec<[i32; 4]> = points.iter().map(|&(x, y)| [x - 6, y - 6, x + 6, y + 6]).collect();
    points
        .iter()
        .zip(labels)
        .map(|(&(x, y), label)| {
            let w = label.chars().count() as i32 * CHAR_WIDTH;
            let (right, left) = (8, -8 - w);
            let candidates =
                [(right, -18), (right, 4), (left, -18), (left, 4), (right, -34), (right, 20), (left, -34), (left, 20)];
            let rect = |(dx, dy): (i32, i32)| [x + dx, y + dy, x + dx + w, y + dy + HEIGHT];
            let pick =
                candidates.into_iter().find(|c| !taken.iter().any(|t| overlaps(t, &rect(*c)))).unwrap_or(candidates[0]);
            taken.push(rect(pick));
            pick
        })
        .collect()
}

/// Horizontal bars of `metric` per method (first method on top) with ±1 sd whiskers.
fn draw_bars<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    task: &str,
    rows: &[&Row],
    metric: Metric,
    theme: &Theme,
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let what = match metric {
        Metric::Sm => "Sm",
        Metric::Return => "evaluation return",
    };
    let area = frame(root, &format!("{task}: {what} per method (mean over seeds, whiskers = ±1 sd)"), &[], theme)?;
    let n = rows.len();
    let stats: Vec<&Stat> = rows.iter().map(|r| metric.of(r)).collect();
    let sd = |s: &Stat| if s.sd.is_finite() { s.sd } else { 0.0 };
    let (lo, hi) = bounds(stats.iter().flat_map(|s| [s.mean - sd(s), s.mean + sd(s), 0.0]));
    let longest = rows.iter().map(|r| r.method.chars().count()).max().unwrap_or(0);
    let x = padded(lo, hi);
    let fx = tick_format(x.start, x.end);
    let mut chart = linear_chart(&area, x, -0.5..n as f64 - 0.5, (longest * 8 + 30) as u32)?;
    let slot = |i: usize| (n - 1 - i) as f64;
    let name = |y: &f64| {
        let i = y.round();
        let hit = (y - i).abs() < 1e-6 && i >= 0.0 && (i as usize) < n;
        if hit { rows[n - 1 - i as usize].method.clone() } else { String::new() }
    };
    styled(&mut chart.configure_mesh(), metric.axis(), "", theme)
        .disable_y_mesh()
        .y_labels(n)
        .y_label_formatter(&name)
        .x_label_formatter(&fx)
        .draw()?;
    for (i, (r, s)) in rows.iter().zip(&stats).enumerate() {
        let (colour, y) = (theme.colour(&r.method), slot(i));
        chart.draw_series([Rectangle::new([(0.0, y - 0.35), (s.mean, y + 0.35)], colour.mix(0.85).filled())])?;
        error_bars(&mut chart, (s.mean, y), (s.sd, 0.0), BLACK)?;
    }
    Ok(())
}

// ---- ours against the paper ----

/// A bar of ours (mean, sd) and, where the paper has it, the paper's (mean, sd).
type Paired = (f64, f64, Option<(f64, f64)>);

/// Two panels, return and Sm / Vanilla, with each method's bar beside the paper's (lighter),
/// whiskers ±1 sd (for the ratio, the Sm sd over Vanilla's mean Sm).
fn draw_against_paper<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    task: &str,
    rows: &[&Row],
    theme: &Theme,
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let legend = vec![("ours".to_string(), RGBColor(60, 60, 60)), ("paper".to_string(), RGBColor(190, 190, 190))];
    let title = format!("{task}: ours (dark) beside the paper's 9 seeds (light); whiskers = ±1 sd");
    let area = frame(root, &title, &legend, theme)?;
    let (left, right) = area.split_horizontally(area.dim_in_pixel().0 / 2);
    let ratio = |mean: f64, sd: f64, r: Option<f64>| r.map(|r| (r, sd * r / mean));
    let returns: Vec<Paired> =
        rows.iter().map(|r| (r.ret.mean, r.ret.sd, r.paper.map(|p| (p.return_mean, p.return_sd)))).collect();
    let sm: Vec<Paired> = rows
        .iter()
        .map(|r| {
            let ours = ratio(r.sm.mean, r.sm.sd, r.sm_ratio).unwrap_or((f64::NAN, f64::NAN));
            let theirs = r.paper.and_then(|p| ratio(p.sm_mean, p.sm_sd, r.paper_sm_ratio));
            (ours.0, ours.1, theirs)
        })
        .collect();
    paired_bars(&left, rows, &returns, "evaluation return", theme)?;
    paired_bars(&right, rows, &sm, "Sm / Vanilla's Sm (lower = smoother)", theme)?;
    Ok(())
}

/// The paper's real-world bars: per method, return and Sm in simulation (`eval`, dark) above
/// the same on held-out dynamics (`deploy`, light); whiskers ±1 sd over seeds.
fn draw_deployment<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    task: &str,
    rows: &[&Row],
    theme: &Theme,
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let legend = vec![
        ("sim, training dynamics".to_string(), RGBColor(60, 60, 60)),
        ("deploy, held-out".to_string(), RGBColor(190, 190, 190)),
    ];
    let title = format!("{task}: 6 s trajectories in simulation (dark) and on held-out dynamics (light); ±1 sd");
    let area = frame(root, &title, &legend, theme)?;
    let (left, right) = area.split_horizontally(area.dim_in_pixel().0 / 2);
    let pair = |sim: &Option<Stat>, deployed: &Option<Stat>| {
        let (m, sd) = sim.as_ref().map_or((f64::NAN, f64::NAN), |s| (s.mean, s.sd));
        (m, sd, deployed.as_ref().map(|d| (d.mean, d.sd)))
    };
    let returns: Vec<Paired> = rows.iter().map(|r| pair(&r.nominal_ret, &r.deploy_ret)).collect();
    let sm: Vec<Paired> = rows.iter().map(|r| pair(&r.nominal_sm, &r.deploy_sm)).collect();
    paired_bars(&left, rows, &returns, "return", theme)?;
    paired_bars(&right, rows, &sm, "Sm (lower = smoother)", theme)?;
    Ok(())
}

/// Horizontal bar pairs per row: ours (method colour) above the paper's (its lighter tint).
fn paired_bars<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    rows: &[&Row],
    values: &[Paired],
    axis: &str,
    theme: &Theme,
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let n = rows.len();
    let fin = |v: f64| if v.is_finite() { v } else { 0.0 };
    let (lo, hi) = bounds(values.iter().flat_map(|(m, sd, p)| {
        let (pm, psd) = p.unwrap_or((0.0, 0.0));
        [m - fin(*sd), m + fin(*sd), pm - psd, pm + psd, 0.0]
    }));
    let longest = rows.iter().map(|r| r.method.chars().count()).max().unwrap_or(0);
    let x = padded(lo, hi);
    let fx = tick_format(x.start, x.end);
    let mut chart = linear_chart(area, x, -0.5..n as f64 - 0.5, (longest * 8 + 30) as u32)?;
    let slot = |i: usize| (n - 1 - i) as f64;
    let name = |y: &f64| {
        let i = y.round();
        let hit = (y - i).abs() < 1e-6 && i >= 0.0 && (i as usize) < n;
        if hit { rows[n - 1 - i as usize].method.clone() } else { String::new() }
    };
    styled(&mut chart.configure_mesh(), axis, "", theme)
        .disable_y_mesh()
        .y_labels(n)
        .y_label_formatter(&name)
        .x_label_formatter(&fx)
        .draw()?;
    for (i, (r, (mean, sd, paper))) in rows.iter().zip(values).enumerate() {
        let (colour, y) = (theme.colour(&r.method), slot(i));
        if mean.is_finite() {
            chart.draw_series([Rectangle::new([(0.0, y + 0.02), (*mean, y + 0.38)], colour.mix(0.9).filled())])?;
            error_bars(&mut chart, (*mean, y + 0.2), (*sd, 0.0), BLACK)?;
        }
        if let Some((pm, psd)) = paper {
            chart.draw_series([Rectangle::new([(0.0, y - 0.38), (*pm, y - 0.02)], colour.mix(0.35).filled())])?;
            error_bars(&mut chart, (*pm, y - 0.2), (*psd, 0.0), RGBColor(110, 110, 110))?;
        }
    }
    Ok(())
}

// ---- action spectra ----

/// The drawn spectra, kept beside the figures: the weights they come from stay on the machine
/// that trained them (they are not committed), so a clone redraws a spectrum from here.
const SPECTRA: &str = "spectra.json";

/// The seed-averaged-over-dimensions amplitude spectrum of one evaluation episode, with the
/// hashes of the weights and config it came from (what makes a kept one still true).
#[derive(Clone, serde::Serialize, serde::Deserialize)]
struct Spectrum {
    cell: String,
    method: String,
    seed: u64,
    convention: Convention,
    model_sha256: String,
    config_sha256: String,
    freqs_hz: Vec<f64>,
    amplitude: Vec<f64>,
}

/// `plots/spectra.json` of an earlier report, or none (with a warning when it cannot be read).
fn kept_spectra(plots: &Path) -> Vec<Spectrum> {
    let path = plots.join(SPECTRA);
    let Ok(text) = std::fs::read_to_string(&path) else { return Vec::new() };
    serde_json::from_str(&text).unwrap_or_else(|e| {
        eprintln!("warning: {} is not a list of spectra ({e}); spectra are drawn from weights only", path.display());
        Vec::new()
    })
}

/// Per method, the spectrum of one deterministic evaluation episode of the seed whose
/// evaluation return is nearest the method's median over seeds.
fn representative_spectra(
    task: &str,
    cells: &[CellResult],
    convention: Convention,
    kept: &[Spectrum],
) -> Vec<Spectrum> {
    let groups = by_method(task, cells);
    if groups.is_empty() {
        return Vec::new();
    }
    let rate_hz = match tasks::make(task) {
        Ok(t) => 1.0 / t.spec().control_dt,
        Err(e) => {
            eprintln!("warning: no spectrum plot for {task}: {e}");
            return Vec::new();
        }
    };
    groups
        .into_iter()
        .filter_map(|(method, cs)| {
            let cell = representative(&cs)?;
            episode_spectrum(cell, rate_hz, convention, kept)
                .map_err(|e| eprintln!("warning: spectrum of {task}/{method}/s{} left out: {e:#}", cell.seed))
                .ok()
        })
        .collect()
}

/// The cell whose evaluation return is nearest the median over `cells` (lower seed on ties).
fn representative<'a>(cells: &[&'a CellResult]) -> Option<&'a CellResult> {
    let mut returns: Vec<f64> = cells.iter().map(|c| c.eval.return_mean).filter(|r| r.is_finite()).collect();
    returns.sort_by(f64::total_cmp);
    let n = returns.len();
    let median = if n == 0 { f64::NAN } else { (returns[(n - 1) / 2] + returns[n / 2]) / 2.0 };
    let distance = |c: &CellResult| {
        let d = (c.eval.return_mean - median).abs();
        if d.is_finite() { d } else { f64::INFINITY }
    };
    cells.iter().copied().min_by(|a, b| distance(a).total_cmp(&distance(b)).then(a.seed.cmp(&b.seed)))
}

/// From the cell's weights where they are here, else from a kept spectrum of the same weights
/// and config. Amplitudes are kept to 6 significant digits, and drawn from those, so that a
/// figure redrawn from `spectra.json` is the one drawn from the weights.
fn episode_spectrum(cell: &CellResult, rate_hz: f64, convention: Convention, kept: &[Spectrum]) -> Result<Spectrum> {
    let name = format!("{}/{}/s{}", cell.task, cell.method, cell.seed);
    let hash = |file| crate::manifest::recorded_hash(&cell.dir, file).unwrap_or_default();
    let (model_sha256, config_sha256) = (hash(crate::files::MODEL), hash(crate::files::CONFIG));
    if !cell.dir.join(crate::files::MODEL).exists() && !model_sha256.is_empty() {
        let same = |s: &&Spectrum| {
            s.model_sha256 == model_sha256 && s.config_sha256 == config_sha256 && s.convention == convention
        };
        if let Some(s) = kept.iter().find(same) {
            return Ok(Spectrum { cell: name, method: cell.method.clone(), ..s.clone() });
        }
    }
    let loaded = crate::run::load(&cell.dir)?;
    let episodes = crate::eval::run_episodes(&loaded.policy, &loaded.config.task, loaded.config.seed, 1)?;
    let Some(episode) = episodes.first() else { bail!("the evaluation produced no episode") };
    let action = tasks::make_with(&loaded.config.task)?.spec().action.clone();
    let per_dim = convention.spectra(&crate::eval::convention_actions(&episode.actions, &action, convention));
    let bins = per_dim.first().map_or(0, Vec::len);
    if bins == 0 {
        bail!("the episode is too short for a spectrum ({} steps)", episode.actions.len());
    }
    let six_digits = |v: f64| format!("{v:.5e}").parse::<f64>().unwrap_or(v);
    let amplitude =
        (0..bins).map(|k| six_digits(per_dim.iter().map(|d| d[k]).sum::<f64>() / per_dim.len() as f64)).collect();
    let freqs_hz = crate::smoothness::bin_frequencies(bins, rate_hz);
    Ok(Spectrum {
        cell: name,
        method: cell.method.clone(),
        seed: cell.seed,
        convention,
        model_sha256,
        config_sha256,
        freqs_hz,
        amplitude,
    })
}

fn draw_spectrum<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    task: &str,
    spectra: &[Spectrum],
    theme: &Theme,
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let title = format!("{task}: action spectrum of one evaluation episode (seed nearest the median return)");
    let legend: Vec<_> =
        spectra.iter().map(|s| (format!("{} (s{})", s.method, s.seed), theme.colour(&s.method))).collect();
    let area = frame(root, &title, &legend, theme)?;
    let (_, f_max) = bounds(spectra.iter().flat_map(|s| s.freqs_hz.iter().copied()));
    let (_, a_max) = bounds(spectra.iter().flat_map(|s| s.amplitude.iter().copied()));
    let a_max = if a_max > 0.0 { a_max } else { 1.0 };
    // Amplitudes below 1e-6 of the peak (exact zeros included) are drawn at that floor.
    let (a_min, _) = bounds(spectra.iter().flat_map(|s| s.amplitude.iter().copied()).filter(|a| *a > 0.0));
    let floor = a_min.max(a_max * 1e-6).min(a_max / 10.0);
    let x = 0.0..f_max.max(1e-9);
    let fx = tick_format(x.start, x.end);
    let mut chart = ChartBuilder::on(&area)
        .margin(15)
        .x_label_area_size(50)
        .y_label_area_size(80)
        .build_cartesian_2d(x, (floor..a_max * 2.0).log_scale())?;
    styled(
        &mut chart.configure_mesh(),
        "frequency (Hz)",
        "amplitude (mean over action dims, actions on [-1, 1])",
        theme,
    )
    .x_label_formatter(&fx)
    .y_label_formatter(&|v| format!("{v:.0e}"))
    .draw()?;
    for s in spectra {
        let points = s.freqs_hz.iter().zip(&s.amplitude).map(|(f, a)| (*f, a.max(floor)));
        chart.draw_series(LineSeries::new(points, theme.colour(&s.method).stroke_width(2)))?;
    }
    Ok(())
}

/// A legged robot's rollout at a glance: the trunk's path seen from above, and the height of
/// each foot over the first `seconds` (a gait diagram: a lifted foot is a swing). `paths` are
/// the geoms' world positions per step, the trunk first; `dt` the control period.
pub fn draw_gait(out: &Path, paths: &[(String, Vec<[f64; 3]>)], dt: f64, seconds: f64) -> Result<()> {
    use plotters::prelude::*;
    let Some((_, trunk)) = paths.first() else { anyhow::bail!("no trunk path to draw") };
    if !font_registered() {
        anyhow::bail!("the gait figure is a PNG and needs {FONT_FILE} (Debian: fonts-dejavu-core)");
    }
    let family = FAMILY;
    let root = BitMapBackend::new(out, SIZE).into_drawing_area();
    root.fill(&WHITE)?;
    let (left, right) = root.split_horizontally(SIZE.0 * 2 / 5);
    let (xs, ys): (Vec<f64>, Vec<f64>) = trunk.iter().map(|p| (p[0], p[1])).unzip();
    let span = |v: &[f64]| v.iter().fold((f64::MAX, f64::MIN), |(a, b), x| (a.min(*x), b.max(*x)));
    let ((x0, x1), (y0, y1)) = (span(&xs), span(&ys));
    let half = ((x1 - x0).max(y1 - y0) / 2.0 + 0.2).max(0.5);
    let (cx, cy) = ((x0 + x1) / 2.0, (y0 + y1) / 2.0);
    let mut top = ChartBuilder::on(&left)
        .caption("trunk path, from above (m)", (family, 18))
        .margin(12)
        .x_label_area_size(30)
        .y_label_area_size(40)
        .build_cartesian_2d(cx - half..cx + half, cy - half..cy + half)?;
    top.configure_mesh().label_style((family, 13)).draw()?;
    top.draw_series(LineSeries::new(trunk.iter().map(|p| (p[0], p[1])), BLUE.stroke_width(2)))?;
    top.draw_series(std::iter::once(Circle::new((trunk[0][0], trunk[0][1]), 5, GREEN.filled())))?;
    let end = trunk[trunk.len() - 1];
    top.draw_series(std::iter::once(Circle::new((end[0], end[1]), 5, RED.filled())))?;
    let steps = ((seconds / dt) as usize).min(trunk.len());
    let feet = &paths[1..];
    let z_max = feet.iter().flat_map(|(_, p)| p[..steps].iter().map(|q| q[2])).fold(0.05, f64::max);
    let mut gait = ChartBuilder::on(&right)
        .caption(format!("foot heights, first {seconds} s (m)"), (family, 18))
        .margin(12)
        .x_label_area_size(30)
        .y_label_area_size(50)
        .build_cartesian_2d(0.0..steps as f64 * dt, 0.0..z_max * 1.1)?;
    gait.configure_mesh().x_desc("time (s)").label_style((family, 13)).draw()?;
    let colours = [RGBColor(31, 119, 180), RGBColor(255, 127, 14), RGBColor(44, 160, 44), RGBColor(214, 39, 40)];
    for (i, (name, p)) in feet.iter().enumerate() {
        let colour = colours[i % colours.len()];
        gait.draw_series(LineSeries::new(
            p[..steps].iter().enumerate().map(|(t, q)| (t as f64 * dt, q[2])),
            colour.stroke_width(2),
        ))?
        .label(name.as_str())
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], colour.stroke_width(2)));
    }
    gait.configure_series_labels().label_font((family, 13)).border_style(BLACK).background_style(WHITE).draw()?;
    root.present()?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gait_figure_is_drawn_from_a_trunk_and_its_feet() {
        let tmp = tempfile::tempdir().unwrap();
        let out = tmp.path().join("gait.png");
        let walk = |phase: f64| -> Vec<[f64; 3]> {
            (0..200).map(|t| [t as f64 * 0.01, 0.0, 0.02 + 0.05 * ((t as f64 * 0.3 + phase).sin().max(0.0))]).collect()
        };
        let paths: Vec<(String, Vec<[f64; 3]>)> = std::iter::once(("trunk".to_string(), walk(0.0)))
            .chain(["FR", "FL", "RR", "RL"].iter().enumerate().map(|(i, l)| (format!("{l}_foot"), walk(i as f64))))
            .collect();
        match draw_gait(&out, &paths, 0.02, 3.0) {
            Ok(()) => assert!(std::fs::metadata(&out).unwrap().len() > 10_000, "an empty figure"),
            Err(e) => assert!(!font_registered() && e.to_string().contains("fonts-dejavu-core"), "{e}"),
        }
        assert!(draw_gait(&out, &[], 0.02, 3.0).unwrap_err().to_string().contains("trunk"));
    }

    fn cell(root: &Path, method: &str, seed: u64, ret: f64, sm: f64, metrics: &str) -> CellResult {
        let dir = root.join("cells/toy").join(method).join(format!("s{seed}"));
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join(crate::run::METRICS), metrics).unwrap();
        crate::report::fake_cell("toy", method, seed, ret, sm, dir)
    }

    fn metrics(offset: f64) -> String {
        let mut s = "iteration,timesteps,ep_return_mean,ep_len_mean\n".to_string();
        for i in 1..=20 {
            let r = if i == 3 { "nan".to_string() } else { format!("{}", -1000.0 + 30.0 * i as f64 + offset) };
            s += &format!("{i},{},{r},200\n", 2048 * i);
        }
        s
    }

    fn check(paths: &[PathBuf]) {
        for p in paths {
            let bytes = std::fs::read(p).unwrap();
            match p.extension().and_then(|e| e.to_str()) {
                Some("png") => assert!(bytes.starts_with(b"\x89PNG\r\n\x1a\n"), "{} is not a PNG", p.display()),
                Some("svg") => {
                    assert!(String::from_utf8_lossy(&bytes).contains("<svg"), "{} is not an SVG", p.display())
                }
                other => panic!("unexpected file {other:?}"),
            }
        }
    }

    #[test]
    fn metrics_rows_align_by_iteration_and_skip_nan() {
        let tmp = tempfile::tempdir().unwrap();
        let cells = vec![
            cell(tmp.path(), "vanilla", 0, -900.0, 0.004, &metrics(0.0)),
            cell(tmp.path(), "vanilla", 1, -950.0, 0.003, &metrics(10.0)),
        ];
        let curves = training_curves("toy", &cells);
        assert_eq!((curves.len(), curves[0].seeds, curves[0].points.len()), (1, 2, 19));
        let (t, mean, lo, hi) = curves[0].points[0];
        assert_eq!((t, mean, lo, hi), (2048.0, -965.0, -970.0, -960.0));
        let refs: Vec<&CellResult> = cells.iter().collect();
        assert_eq!(representative(&refs).map(|c| c.seed), Some(0));
        // A committed cell keeps only metrics.csv.gz: the same rows come back from it.
        let gz_dir = tmp.path().join("committed");
        std::fs::create_dir_all(&gz_dir).unwrap();
        let mut gz = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::default());
        std::io::Write::write_all(&mut gz, metrics(0.0).as_bytes()).unwrap();
        std::fs::write(gz_dir.join(format!("{}.gz", crate::run::METRICS)), gz.finish().unwrap()).unwrap();
        assert_eq!(read_metrics(&gz_dir).unwrap(), read_metrics(&cells[0].dir).unwrap());
        assert_eq!(read_metrics(&gz_dir).unwrap().len(), 19);
    }

    #[test]
    fn write_all_produces_pngs_and_svgs() {
        let tmp = tempfile::tempdir().unwrap();
        let mut cells = Vec::new();
        for (k, method) in ["vanilla", "caps", "lipsnet", "my_new_method"].iter().enumerate() {
            for seed in 0..3 {
                let ret = -900.0 - 100.0 * k as f64 - 10.0 * seed as f64;
                let sm = 0.004 / (k + 1) as f64 + 1e-4 * seed as f64;
                cells.push(cell(tmp.path(), method, seed, ret, sm, &metrics(5.0 * seed as f64)));
            }
        }
        let report = crate::report::build(&cells, vec![], &[], Convention::Paper);
        // "toy" is no registered task, so the spectrum is left out with a warning.
        let paths = write_all(tmp.path(), &report, &cells).unwrap();
        let names: Vec<String> = paths.iter().map(|p| p.file_name().unwrap().to_string_lossy().into_owned()).collect();
        for stem in ["curves_toy", "scatter_toy", "bars_sm_toy", "bars_return_toy"] {
            assert!(names.contains(&format!("{stem}.svg")), "{names:?}");
            assert_eq!(names.contains(&format!("{stem}.png")), font_registered(), "{names:?}");
        }
        assert!(paths.iter().all(|p| p.starts_with(tmp.path().join("plots"))));
        assert!(!names.iter().any(|n| n.starts_with("paper_")), "the paper has no 'toy' task: {names:?}");
        check(&paths);
    }

    #[test]
    fn the_paper_figure_is_drawn_where_the_paper_has_the_task() {
        let tmp = tempfile::tempdir().unwrap();
        let cells: Vec<CellResult> = ["vanilla", "caps", "lipsnet+caps"]
            .iter()
            .enumerate()
            .map(|(k, m)| {
                crate::report::fake_cell(
                    "pendulum",
                    m,
                    0,
                    -900.0 - 50.0 * k as f64,
                    0.8 - 0.1 * k as f64,
                    tmp.path().into(),
                )
            })
            .collect();
        let report = crate::report::build(&cells, vec![], &[], Convention::Paper);
        let caps = report.rows.iter().find(|r| r.method == "caps").unwrap();
        assert_eq!(caps.paper.map(|p| p.return_mean), Some(-940.0));
        assert!(
            (caps.sm_ratio.unwrap() - 0.7 / 0.8).abs() < 1e-12
                && (caps.paper_sm_ratio.unwrap() - 0.73 / 0.77).abs() < 1e-12
        );
        assert!(report.rows.iter().find(|r| r.method == "lipsnet+caps").unwrap().paper.is_none());
        let paths = write_all(tmp.path(), &report, &cells).unwrap();
        let names: Vec<String> = paths.iter().map(|p| p.file_name().unwrap().to_string_lossy().into_owned()).collect();
        assert!(names.contains(&"paper_pendulum.svg".to_string()), "{names:?}");
        check(&paths);
        // On the caps scale the paper's numbers do not apply: no paper columns, no figure.
        let caps_scale = crate::report::build(&cells, vec![], &[], Convention::Caps);
        assert!(caps_scale.rows.iter().all(|r| r.paper.is_none()));
        assert!(!caps_scale.markdown().contains("paper Sm"));
    }

    #[test]
    fn spectrum_figure_draws_from_synthetic_spectra_and_svg_needs_no_font() {
        let tmp = tempfile::tempdir().unwrap();
        let spectrum = |method: &str, k: f64| {
            let amplitude: Vec<f64> = (0..100).map(|i| if i == 0 { 0.0 } else { (-(i as f64) / k).exp() }).collect();
            Spectrum {
                cell: format!("toy/{method}/s1"),
                method: method.into(),
                seed: 1,
                convention: Convention::Paper,
                model_sha256: String::new(),
                config_sha256: String::new(),
                freqs_hz: crate::smoothness::bin_frequencies(100, 20.0),
                amplitude,
            }
        };
        let spectra = [spectrum("vanilla", 30.0), spectrum("caps", 5.0)];
        let mut theme = Theme::new(["vanilla", "caps"].into_iter());
        let paths =
            render(tmp.path(), "spectrum_toy", "toy", &Figure::Spectrum(&spectra), &theme, font_registered()).unwrap();
        assert_eq!(paths.len(), if font_registered() { 2 } else { 1 });
        check(&paths);
        // The SVG path must not need font metrics: an unregistered family stands in for a
        // missing font file, for every kind of figure.
        theme.family = "no-such-font-family";
        let report = crate::report::build(
            &[cell(tmp.path(), "vanilla", 0, -1.0, 0.1, &metrics(0.0))],
            vec![],
            &[],
            Convention::Paper,
        );
        let rows: Vec<&Row> = report.rows.iter().collect();
        let curves =
            [Curve { method: "vanilla".into(), seeds: 1, points: vec![(0.0, 1.0, 0.0, 2.0), (1.0, 2.0, 1.0, 3.0)] }];
        let figures = [
            Figure::Spectrum(&spectra),
            Figure::Curves(&curves),
            Figure::Scatter(&rows),
            Figure::Bars(&rows, Metric::Sm),
        ];
        for (i, f) in figures.iter().enumerate() {
            let paths = render(tmp.path(), &format!("nofont{i}"), "toy", f, &theme, false).unwrap();
            check(&paths);
        }
    }

    /// Renders a real sweep for a look: `PLOTS_DEMO_DIR=/path/to/sweep cargo test --release -p
    /// workbench plots::tests::demo -- --ignored --nocapture`.
    #[test]
    #[ignore]
    fn demo() {
        let Ok(dir) = std::env::var("PLOTS_DEMO_DIR") else { return };
        let dir = PathBuf::from(dir);
        let (cells, missing) = crate::report::collect(&dir).unwrap();
        let report = crate::report::build(&cells, missing, &[], Convention::Paper);
        for p in write_all(&dir, &report, &cells).unwrap() {
            println!("{}", p.display());
        }
    }
}
