//! The action filters against scipy (fixtures from scripts/make_filter_fixtures.py), and the
//! filtered task: reset per episode, resumable bitwise, the task fed exactly the filter's output.

use tasks::action_filter::{ActionFilter, FilterSpec};
use tasks::{Task, TaskParams};

#[derive(serde::Deserialize)]
struct Case {
    order: usize,
    cutoff_hz: f64,
    rate_hz: f64,
    b: Vec<f64>,
    a: Vec<f64>,
    x: Vec<f64>,
    y: Vec<f64>,
}

#[test]
fn butterworth_matches_scipy_butter_and_lfilter_within_1e_9() {
    #[derive(serde::Deserialize)]
    struct Fixtures {
        cases: Vec<Case>,
    }
    let fixtures: Fixtures = serde_json::from_str(include_str!("data/butterworth.json")).unwrap();
    assert!(fixtures.cases.len() >= 6);
    for c in fixtures.cases {
        let spec = FilterSpec::Butterworth { order: c.order, cutoff_hz: c.cutoff_hz };
        let (b, a) = spec.coefficients(1.0 / c.rate_hz).unwrap();
        let close = |x: &[f64], y: &[f64]| x.len() == y.len() && x.iter().zip(y).all(|(p, q)| (p - q).abs() < 1e-9);
        assert!(close(&b, &c.b) && close(&a, &c.a), "order {} at {} Hz: b {b:?} a {a:?}", c.order, c.cutoff_hz);
        let mut f = ActionFilter::new(b, a, 1);
        let y: Vec<f64> =
            c.x.iter()
                .map(|&x| {
                    let mut v = [x];
                    f.apply(&mut v);
                    v[0]
                })
                .collect();
        let worst = y.iter().zip(&c.y).map(|(p, q)| (p - q).abs()).fold(0.0, f64::max);
        assert!(worst < 1e-9, "order {} at {} Hz: output off by {worst}", c.order, c.cutoff_hz);
    }
}

fn filtered(kind: &str) -> TaskParams {
    let mut p = TaskParams::named("pendulum");
    let filter: toml::Table = toml::from_str(kind).unwrap();
    p.options.insert("action_filter".into(), toml::Value::Table(filter));
    p
}

/// Steps with a fixed action sequence; returns the applied actions and the observations.
fn roll(task: &mut dyn Task, seed: u64, steps: usize) -> (Vec<f32>, Vec<f32>) {
    let mut obs = vec![0.0; task.spec().obs_dim()];
    task.reset(Some(seed), &mut obs);
    let (mut applied, mut seen) = (Vec::new(), Vec::new());
    for i in 0..steps {
        let action = [if (i / 7) % 2 == 0 { 1.5 } else { -1.5 }];
        task.step(&action, &mut obs);
        applied.extend_from_slice(task.applied_action().unwrap_or(&action));
        seen.extend_from_slice(&obs);
    }
    (applied, seen)
}

#[test]
fn a_filtered_task_resets_per_episode_feeds_the_filter_output_and_resumes_bitwise() {
    for kind in ["kind = \"ema\"\nalpha = 0.3", "kind = \"butterworth\"\norder = 2\ncutoff_hz = 2.0"] {
        let mut task = tasks::make_with(&filtered(kind)).unwrap();
        let (applied, seen) = roll(task.as_mut(), 4, 40);
        // The first action is held (no transient), the square wave comes out smoothed.
        assert_eq!(applied[0], 1.5);
        assert!(applied.iter().any(|a| a.abs() < 1.4), "{kind}: nothing was filtered");
        // The task got exactly the filtered actions.
        let mut plain = tasks::make_with(&TaskParams::named("pendulum")).unwrap();
        let mut obs = vec![0.0; 3];
        plain.reset(Some(4), &mut obs);
        let mut plain_seen = Vec::new();
        for a in &applied {
            plain.step(&[*a], &mut obs);
            plain_seen.extend_from_slice(&obs);
        }
        assert_eq!(plain_seen, seen, "{kind}");
        // A second episode starts afresh: the same as the first.
        assert_eq!(roll(task.as_mut(), 4, 40), (applied.clone(), seen.clone()), "{kind}: state leaked across episodes");
        // Mid-episode state saved and loaded into a new task continues bitwise.
        let mut obs = vec![0.0; 3];
        task.reset(Some(9), &mut obs);
        for _ in 0..5 {
            task.step(&[1.0], &mut obs);
        }
        let state = task.save_state();
        let mut other = tasks::make_with(&filtered(kind)).unwrap();
        other.load_state(&state).unwrap();
        let (mut o1, mut o2) = (vec![0.0; 3], vec![0.0; 3]);
        for _ in 0..5 {
            task.step(&[-1.0], &mut o1);
            other.step(&[-1.0], &mut o2);
            assert_eq!((o1.clone(), task.applied_action()), (o2.clone(), other.applied_action()), "{kind}");
        }
        // An unfiltered task's state is refused by a filtered one, clearly.
        let e = tasks::make_with(&filtered(kind)).unwrap().load_state(&plain.save_state()).unwrap_err();
        assert!(e.to_string().contains("action filter"), "{e}");
    }
}

#[test]
fn bad_filter_options_are_errors_that_name_them() {
    let e = tasks::make_with(&filtered("kind = \"median\"")).err().unwrap().to_string();
    assert!(e.contains("task.action_filter") && e.contains("median"), "{e}");
    let e = tasks::make_with(&filtered("kind = \"ema\"\nalpha = 2.0")).err().unwrap().to_string();
    assert!(e.contains("task.action_filter.alpha"), "{e}");
    let e = tasks::make_with(&filtered("kind = \"ema\"\nalpah = 0.2")).err().unwrap().to_string();
    assert!(e.contains("alpah"), "{e}");
    // Pendulum runs at 20 Hz: a 12 Hz cutoff is above its Nyquist frequency.
    let e =
        tasks::make_with(&filtered("kind = \"butterworth\"\norder = 2\ncutoff_hz = 12.0")).err().unwrap().to_string();
    assert!(e.contains("cutoff_hz") && e.contains("10 Hz"), "{e}");
}
