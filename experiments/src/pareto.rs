//! The smoothness–return trade-off as Pareto fronts: per task, each method's non-dominated grid
//! points (higher return, lower Sm) and the front over all methods, from a report's rows.
//!
//! A grid point is a report row whose method carries a point (`caps@caps.lambda_t=0.1`, see
//! [`crate::bench::Cell::variant`]); a method without a grid contributes its one row.

use crate::bench::split_variant;
use serde::Serialize;
use std::collections::BTreeMap;

/// Indices of the non-dominated points of `(return, sm)` pairs, where a higher return and a
/// lower Sm are better, sorted by Sm (smoothest first). A point is dominated when another is at
/// least as good on both and better on one. Of exact duplicates only the first is kept, so a
/// front never lists one trade-off twice. Points with a non-finite value are never on it.
pub fn non_dominated(points: &[(f64, f64)]) -> Vec<usize> {
    let finite = |(r, s): (f64, f64)| r.is_finite() && s.is_finite();
    let dominates = |a: (f64, f64), b: (f64, f64)| a.0 >= b.0 && a.1 <= b.1 && (a.0 > b.0 || a.1 < b.1);
    let mut front: Vec<usize> = (0..points.len())
        .filter(|&i| finite(points[i]))
        .filter(|&i| !points.iter().any(|&q| finite(q) && dominates(q, points[i])))
        .filter(|&i| !points[..i].contains(&points[i]))
        .collect();
    front.sort_by(|&a, &b| points[a].1.total_cmp(&points[b].1).then(points[b].0.total_cmp(&points[a].0)));
    front
}

/// One point of a front: a report row's means, its spread over seeds and its settings.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct FrontPoint {
    /// The report row's method, with its grid point.
    pub variant: String,
    pub method: String,
    /// `(key, value)` of the grid axes, `params.` dropped from the keys.
    pub settings: Vec<(String, String)>,
    pub return_mean: f64,
    pub return_sd: f64,
    pub sm_mean: f64,
    pub sm_sd: f64,
}

/// A task's front for one method (`method` = its name) or over all of them (`method` = "all").
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Front {
    pub task: String,
    pub method: String,
    /// Non-dominated points, smoothest first.
    pub points: Vec<FrontPoint>,
    /// Return given up per 10 % of Sm removed, along the front from its highest-return end to
    /// its smoothest: (R_top − R_smooth) / ((Sm_top − Sm_smooth) / Sm_top / 0.1). `None` for a
    /// front of one point.
    pub return_lost_per_10pct_smoother: Option<f64>,
}

/// [`Front::return_lost_per_10pct_smoother`] of points sorted smoothest first.
pub fn return_lost_per_10pct(points: &[FrontPoint]) -> Option<f64> {
    let (smooth, top) = (points.first()?, points.last()?);
    let gained = (top.sm_mean - smooth.sm_mean) / top.sm_mean;
    (points.len() > 1 && gained > 0.0).then(|| (top.return_mean - smooth.return_mean) / (gained * 10.0))
}

impl FrontPoint {
    /// The point of a report row: its method (with any grid point) and the means and sds of
    /// its return and Sm over seeds.
    /// A filter row's strength is its setting, so that a filter's rows make one front:
    /// `vanilla+ema(0.2)` is method `vanilla+ema` at `alpha=0.2`, `vanilla+butter(2,3Hz)`
    /// method `vanilla+butter(2)` at `cutoff_hz=3`.
    pub fn of_row(variant: &str, (return_mean, return_sd): (f64, f64), (sm_mean, sm_sd): (f64, f64)) -> Self {
        let (method, settings) = split_variant(variant);
        let mut settings: Vec<(String, String)> =
            settings.into_iter().map(|(k, v)| (k.to_string(), v.to_string())).collect();
        let method = match filter_strength(method) {
            Some((family, key, value)) => {
                settings.insert(0, (key.to_string(), value));
                family
            }
            None => method.to_string(),
        };
        Self { variant: variant.to_string(), method, settings, return_mean, return_sd, sm_mean, sm_sd }
    }
}

/// The front a report row's points belong to: its method without the grid point, or a filter
/// row's family (`vanilla+ema` for `vanilla+ema(0.2)`); see [`FrontPoint::of_row`].
pub fn family(variant: &str) -> String {
    let method = split_variant(variant).0;
    filter_strength(method).map_or_else(|| method.to_string(), |(family, _, _)| family)
}

/// A filter row's family and strength (see [`FrontPoint::of_row`]), or `None` for other rows.
fn filter_strength(method: &str) -> Option<(String, &'static str, String)> {
    let (base, filter) = method.split_once('+')?;
    let inner = |f: &str, name: &str| f.strip_prefix(name)?.strip_prefix('(')?.strip_suffix(')').map(str::to_string);
    for trained in ["", "trained-"] {
        let Some(f) = filter.strip_prefix(trained) else { continue };
        if let Some(alpha) = inner(f, "ema") {
            return Some((format!("{base}+{trained}ema"), "alpha", alpha));
        }
        if let Some((order, cutoff)) = inner(f, "butter").as_deref().and_then(|a| a.split_once(',')) {
            let cutoff = cutoff.strip_suffix("Hz")?.to_string();
            return Some((format!("{base}+{trained}butter({order})"), "cutoff_hz", cutoff));
        }
    }
    None
}

/// Every task's per-method fronts and its all-method front, from `(task, point)` per report
/// row, for tasks where some method has more than one grid point (a sweep without a grid has
/// no trade-off curve to draw).
pub fn fronts<'a>(rows: impl IntoIterator<Item = (&'a str, FrontPoint)>) -> Vec<Front> {
    let mut by_task: BTreeMap<&str, Vec<FrontPoint>> = BTreeMap::new();
    for (task, point) in rows {
        by_task.entry(task).or_default().push(point);
    }
    let mut out = Vec::new();
    for (task, points) in by_task {
        let mut methods: Vec<&str> = points.iter().map(|p| p.method.as_str()).collect();
        methods.dedup();
        let gridded = methods.iter().any(|m| points.iter().filter(|p| p.method == *m).count() > 1);
        if !gridded {
            continue;
        }
        let front_of = |name: &str, pts: Vec<&FrontPoint>| {
            let pairs: Vec<(f64, f64)> = pts.iter().map(|p| (p.return_mean, p.sm_mean)).collect();
            let points: Vec<FrontPoint> = non_dominated(&pairs).into_iter().map(|i| pts[i].clone()).collect();
            Front {
                task: task.to_string(),
                method: name.to_string(),
                return_lost_per_10pct_smoother: return_lost_per_10pct(&points),
                points,
            }
        };
        for m in &methods {
            out.push(front_of(m, points.iter().filter(|p| p.method == *m).collect()));
        }
        out.push(front_of("all", points.iter().collect()));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_front_keeps_the_non_dominated_points_once() {
        let points = [
            (-150.0, 0.9), // 0: on the front (best return)
            (-200.0, 0.5), // 1: on the front
            (-210.0, 0.6), // 2: dominated by 1
            (-200.0, 0.5), // 3: a duplicate of 1: left out
            (-150.0, 1.2), // 4: same return as 0, rougher: dominated
            (-300.0, 0.5), // 5: same Sm as 1, lower return: dominated
            (-400.0, 0.2), // 6: on the front (smoothest)
            (f64::NAN, 0.1),
            (-420.0, 0.2), // 8: dominated by 6 (a tie on Sm)
        ];
        assert_eq!(non_dominated(&points), vec![6, 1, 0]);
        // Dominated duplicates go with what dominates them.
        assert_eq!(non_dominated(&[(1.0, 1.0), (0.0, 2.0), (0.0, 2.0)]), vec![0]);
        assert_eq!(non_dominated(&[]), Vec::<usize>::new());
        assert_eq!(non_dominated(&[(3.0, 1.0), (3.0, 1.0)]), vec![0]);
    }

    #[test]
    fn a_filter_s_rows_make_one_front_over_its_strength() {
        let p = FrontPoint::of_row("vanilla+ema(0.2)", (-1.0, 0.0), (0.5, 0.0));
        assert_eq!((p.method.as_str(), p.settings.clone()), ("vanilla+ema", vec![("alpha".into(), "0.2".into())]));
        let p = FrontPoint::of_row("vanilla+trained-butter(2,3Hz)", (-1.0, 0.0), (0.5, 0.0));
        assert_eq!(p.method, "vanilla+trained-butter(2)");
        assert_eq!(p.settings, vec![("cutoff_hz".to_string(), "3".to_string())]);
        let p = FrontPoint::of_row("vanilla+ema(0.2)@ppo.ent_coef=0.0", (-1.0, 0.0), (0.5, 0.0));
        assert_eq!(p.method, "vanilla+ema");
        assert_eq!(p.settings.len(), 2);
        // Method names with a `+` that are no filter stay as they are.
        assert_eq!(FrontPoint::of_row("lipsnet+caps", (0.0, 0.0), (0.0, 0.0)).method, "lipsnet+caps");
        let rows = ["vanilla", "vanilla+ema(0.8)", "vanilla+ema(0.2)"]
            .map(|v| ("pendulum", FrontPoint::of_row(v, (-1.0, 0.0), (0.5, 0.0))));
        let fronts = fronts(rows);
        assert!(fronts.iter().any(|f| f.method == "vanilla+ema"), "{fronts:?}");
    }

    fn point(variant: &str, ret: f64, sm: f64) -> FrontPoint {
        let (method, settings) = split_variant(variant);
        FrontPoint {
            variant: variant.into(),
            method: method.into(),
            settings: settings.into_iter().map(|(k, v)| (k.into(), v.into())).collect(),
            return_mean: ret,
            return_sd: 1.0,
            sm_mean: sm,
            sm_sd: 0.1,
        }
    }

    #[test]
    fn return_lost_per_ten_percent_is_read_off_the_front_s_ends() {
        // From Sm 1.0 at −100 to Sm 0.5 at −300: 50 % smoother for 200 of return, 40 per 10 %.
        let front = [point("caps@caps.lambda_t=1", -300.0, 0.5), point("caps@caps.lambda_t=0.01", -100.0, 1.0)];
        assert!((return_lost_per_10pct(&front).unwrap() - 40.0).abs() < 1e-9);
        assert_eq!(return_lost_per_10pct(&front[..1]), None);
    }

    #[test]
    fn fronts_per_method_and_over_all() {
        let cells: Vec<_> = [
            ("caps@caps.lambda_t=0.01", -150.0, 0.9),
            ("caps@caps.lambda_t=0.1", -160.0, 0.6),
            ("caps@caps.lambda_t=1", -170.0, 0.7),
            ("l2c2@l2c2.lambda_upper=1", -140.0, 1.0),
            ("l2c2@l2c2.lambda_upper=10", -300.0, 0.3),
            ("vanilla", -145.0, 1.1),
        ]
        .iter()
        .map(|(m, r, s)| crate::report::fake_cell("pendulum", m, 0, *r, *s, Default::default()))
        .collect();
        let paper = crate::smoothness::Convention::Paper;
        let fronts = crate::report::build(&cells, vec![], &[], paper).fronts;
        let names: Vec<&str> = fronts.iter().map(|f| f.method.as_str()).collect();
        assert_eq!(names, ["vanilla", "caps", "l2c2", "all"], "in the report's method order");
        let caps: Vec<&str> = fronts[1].points.iter().map(|p| p.variant.as_str()).collect();
        assert_eq!(caps, ["caps@caps.lambda_t=0.1", "caps@caps.lambda_t=0.01"], "λ 1 is dominated by λ 0.1");
        assert_eq!(fronts[1].points[0].settings, vec![("caps.lambda_t".to_string(), "0.1".to_string())]);
        let all: Vec<&str> = fronts[3].points.iter().map(|p| p.variant.as_str()).collect();
        assert_eq!(
            all,
            [
                "l2c2@l2c2.lambda_upper=10",
                "caps@caps.lambda_t=0.1",
                "caps@caps.lambda_t=0.01",
                "l2c2@l2c2.lambda_upper=1"
            ]
        );
        // Without a grid there is no front to draw.
        let plain: Vec<_> = cells.into_iter().filter(|c| !c.method.contains('@')).collect();
        assert!(crate::report::build(&plain, vec![], &[], paper).fronts.is_empty());
    }
}
