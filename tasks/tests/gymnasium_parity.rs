//! Our tasks against values recorded from the real Gymnasium 1.2.0 environments
//! (tests/data/*.json, made by scripts/make_fixtures.py): same state and actions in,
//! same observations, rewards, reward terms and termination out.

use serde_json::Value;
use tasks::Task;
use tasks::ant::{Ant, AntConfig};
use tasks::pendulum::{Pendulum, PendulumConfig};
use tasks::reacher::{Reacher, ReacherConfig};

fn fixture(name: &str) -> Value {
    let path = format!("{}/tests/data/{name}.json", env!("CARGO_MANIFEST_DIR"));
    serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap()
}

fn floats(v: &Value) -> Vec<f64> {
    v.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect()
}

fn assert_close(what: &str, got: &[f64], want: &[f64], tol: f64) {
    assert_eq!(got.len(), want.len(), "{what}: length");
    for (i, (g, w)) in got.iter().zip(want).enumerate() {
        assert!((g - w).abs() <= tol * (1.0 + w.abs()), "{what}[{i}]: got {g}, want {w}");
    }
}

fn as_f64(obs: &[f32]) -> Vec<f64> {
    obs.iter().map(|x| *x as f64).collect()
}

/// Replays one fixture case through `task`, which the caller has put in the case's start
/// state (`obs` is what that returned).
fn replay(task: &mut dyn Task, case: &Value, mut obs: Vec<f32>) {
    let name = case["name"].as_str().unwrap();
    assert_close(&format!("{name} initial obs"), &as_f64(&obs), &floats(&case["initial_obs"]), 1e-6);
    for (k, step) in case["steps"].as_array().unwrap().iter().enumerate() {
        let action: Vec<f32> = floats(&step["action"]).iter().map(|a| *a as f32).collect();
        let r = task.step(&action, &mut obs);
        let at = format!("{name} step {k}");
        assert_close(&format!("{at} obs"), &as_f64(&obs), &floats(&step["obs"]), 1e-6);
        // Our actions are f32 (the policy's dtype); the fixture's are f64, so the control
        // cost differs by up to ~1e-8 through the action's rounding alone.
        assert_close(&format!("{at} reward"), &[r.reward], &[step["reward"].as_f64().unwrap()], 1e-7);
        assert_eq!(r.terminated, step["terminated"].as_bool().unwrap(), "{at} terminated");
        assert_eq!(r.truncated, step["truncated"].as_bool().unwrap(), "{at} truncated");
        let terms = task.reward_terms();
        assert!(!terms.is_empty(), "{at}: the task reports its reward terms");
        for (term, value) in terms {
            let want = step["info"][term].as_f64().unwrap_or_else(|| panic!("fixture lacks {term}"));
            assert_close(&format!("{at} {term}"), &[value], &[want], 1e-7);
        }
    }
}

#[test]
fn pendulum_matches_gymnasium_including_clips_and_angle_wrap() {
    let fx = fixture("pendulum_v1");
    let mut task = Pendulum::new(PendulumConfig::default());
    for case in fx["cases"].as_array().unwrap() {
        let s = floats(&case["initial_state"]);
        let mut obs = [0.0f32; 3];
        task.set_state(s[0], s[1], &mut obs);
        assert_close("initial obs", &as_f64(&obs), &floats(&case["initial_obs"]), 0.0);
        for step in case["steps"].as_array().unwrap() {
            let r = task.step(&[step["action"][0].as_f64().unwrap() as f32], &mut obs);
            // float32 observations and the f64 state agree to the last bit.
            assert_close("obs", &as_f64(&obs), &floats(&step["obs"]), 0.0);
            assert_close("state", &task.state, &floats(&step["state"]), 0.0);
            assert_close("reward", &[r.reward], &[step["reward"].as_f64().unwrap()], 1e-15);
            assert!(!r.terminated && !r.truncated);
        }
    }
}

#[test]
fn pendulum_truncates_at_200_steps_and_reset_draws_in_range() {
    let mut task = Pendulum::new(PendulumConfig::default());
    let obs = task.reset_obs(Some(7));
    let [th, thdot] = task.state;
    assert!((-std::f64::consts::PI..std::f64::consts::PI).contains(&th) && (-1.0..1.0).contains(&thdot));
    assert_eq!(obs, vec![th.cos() as f32, th.sin() as f32, thdot as f32]);
    for t in 1..=200 {
        let (_, _, terminated, truncated) = task.step_obs(&[0.0]);
        assert!(!terminated);
        assert_eq!(truncated, t == 200, "step {t}");
    }
}

#[test]
fn reacher_matches_gymnasium_obs_rewards_terms() {
    let fx = fixture("reacher_v4");
    let mut reacher = Reacher::new(ReacherConfig::default()).unwrap();
    for case in fx["cases"].as_array().unwrap() {
        let mut obs = vec![0.0f32; 11];
        reacher.set_state(&floats(&case["initial_qpos"]), &floats(&case["initial_qvel"]), &mut obs);
        replay(&mut reacher, case, obs);
    }
}

#[test]
fn ant_matches_gymnasium_obs_rewards_terms_and_termination() {
    let fx = fixture("ant_v4");
    let mut ant = Ant::new(AntConfig::default()).unwrap();
    let mut saw_termination = false;
    for case in fx["cases"].as_array().unwrap() {
        let mut obs = vec![0.0f32; 27];
        ant.set_state(&floats(&case["initial_qpos"]), &floats(&case["initial_qvel"]), &mut obs);
        saw_termination |= case["steps"].as_array().unwrap().iter().any(|s| s["terminated"].as_bool().unwrap());
        replay(&mut ant, case, obs);
    }
    assert!(saw_termination, "the fixture must exercise termination");
}

#[test]
fn reacher_reset_follows_gymnasium_distribution_and_truncates_at_50() {
    let mut task = Reacher::new(ReacherConfig::default()).unwrap();
    for seed in 0..20 {
        let obs = task.reset_obs(Some(seed));
        let data = task.physics().unwrap();
        let (qpos, qvel) = (data.qpos(), data.qvel());
        assert!(qpos[0].abs() <= 0.1 && qpos[1].abs() <= 0.1, "arm noise within ±0.1");
        assert!(qpos[2].hypot(qpos[3]) < 0.2, "goal inside the 0.2 disc");
        assert!(qvel[0].abs() <= 0.005 && qvel[1].abs() <= 0.005 && qvel[2] == 0.0 && qvel[3] == 0.0);
        // layout: cos q0, cos q1, sin q0, sin q1, target xy, qvel[0:2], fingertip - target (z = 0)
        assert_eq!(obs[0], qpos[0].cos() as f32);
        assert_eq!(obs[3], qpos[1].sin() as f32);
        assert_eq!(obs[4], qpos[2] as f32);
        assert_eq!(obs[7], qvel[1] as f32);
        assert_eq!(obs[10], 0.0);
    }
    for t in 1..=50 {
        let (_, _, terminated, truncated) = task.step_obs(&[0.3, -0.3]);
        assert!(!terminated);
        assert_eq!(truncated, t == 50);
    }
}

#[test]
fn ant_reset_is_seeded_and_observation_is_qpos_tail_then_qvel() {
    let mut task = Ant::new(AntConfig::default()).unwrap();
    let a = task.reset_obs(Some(11));
    let data = task.physics().unwrap();
    let expect: Vec<f32> = data.qpos()[2..].iter().chain(data.qvel()).map(|x| *x as f32).collect();
    assert_eq!(a, expect);
    assert!((data.qpos()[2] - 0.75).abs() <= 0.1);
    let b = task.reset_obs(Some(11));
    assert_eq!(a, b, "same seed, same reset");
    let c = task.reset_obs(None);
    assert_ne!(a, c, "no seed continues the stream");
    assert_eq!(task.spec().max_episode_steps, 1000);
    assert!((task.spec().control_dt - 0.05).abs() < 1e-12);
}
