//! `workbench export`: the ONNX file, run by tract (not by the workbench), gives the workbench's
//! deterministic actions on 1000 random observations to 1e-5, for every architecture ×
//! regulariser, LipsNet's other activations and placements, and a normalised robotics policy.

use methods::lipsnet::LipsNetInput;
use methods::{Activation, Architecture, Family, Method, MethodParams, Regularizer};
use tract_onnx::prelude::*;
use workbench::export;
use workbench::policy::Policy;
use workbench::ppo::{PpoConfig, Trainer};

const PROBES: usize = 1000;

/// Load `path` and run it on `obs` (row-major, `obs_dim` wide), as the README shows.
fn run_with_tract(path: &std::path::Path, obs: &[f32], obs_dim: usize) -> Vec<f32> {
    let rows = obs.len() / obs_dim;
    let model = tract_onnx::onnx()
        .model_for_path(path)
        .unwrap()
        .with_input_fact(0, f32::fact([rows, obs_dim]).into())
        .unwrap()
        .into_optimized()
        .unwrap()
        .into_runnable()
        .unwrap();
    let input = Tensor::from_shape(&[rows, obs_dim], obs).unwrap();
    let out = model.run(tvec!(input.into())).unwrap();
    out[0].to_plain_array_view::<f32>().unwrap().iter().copied().collect()
}

/// Export `policy`, run the file with tract on 1000 random observations, and return the largest
/// difference from the workbench's clipped action mean.
fn round_trip(policy: &Policy, action: &tasks::BoxSpace, label: &str) -> f32 {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("policy.onnx");
    let model = export::policy_model(policy, action, &[("method", label.to_string())]).unwrap();
    export::write(&model, &path).unwrap();
    let obs = export::probe_observations(policy, PROBES, 7);
    let want = export::reference_actions(policy, action, &obs).unwrap();
    let got = run_with_tract(&path, &obs, policy.obs_dim);
    assert_eq!(got.len(), want.len(), "{label}");
    // The probes must reach the clip and the interior both, or the check is weaker than it looks.
    let at_bound = want.iter().zip(action.low.iter().cycle().zip(action.high.iter().cycle()));
    let clipped = at_bound.filter(|(a, (lo, hi))| *a == *lo || *a == *hi).count();
    assert!(clipped < want.len(), "{label}: every probe action is clipped");
    export::max_abs_difference(&got, &want)
}

fn pendulum_trained(method: Method) -> (Trainer, tasks::BoxSpace) {
    let cfg = PpoConfig { n_steps: 128, batch_size: 64, n_epochs: 2, n_envs: 2, ..PpoConfig::default() };
    let mut t = Trainer::new(&tasks::TaskParams::named("pendulum"), cfg, method, 1).unwrap();
    t.run(3 * 256, &mut |_, _| Ok(())).unwrap();
    let action = tasks::make("pendulum").unwrap().spec().action.clone();
    (t, action)
}

#[test]
fn all_twelve_combinations_round_trip_through_tract() {
    for a in Architecture::ALL {
        for r in Regularizer::built_in() {
            let label = format!("{}+{}", a.name(), r.name());
            let (method, _) = Method::new(&label, MethodParams::default()).unwrap();
            let (t, action) = pendulum_trained(method);
            let err = round_trip(&t.policy, &action, &label);
            assert!(err <= export::TOLERANCE, "{label}: max |onnx − workbench| = {err:e}");
        }
    }
}

#[test]
fn lipsnet_round_trips_with_each_activation_and_on_raw_observations() {
    for (act, input) in [
        (Activation::Tanh, LipsNetInput::Extractor),
        (Activation::Relu, LipsNetInput::Extractor),
        (Activation::Elu, LipsNetInput::Obs),
    ] {
        let mut params = MethodParams::default();
        params.lipsnet.f_activation = act;
        params.lipsnet.input = input;
        let (method, _) = Method::new("lipsnet", params).unwrap();
        let (t, action) = pendulum_trained(method);
        let label = format!("lipsnet f {act:?}, input {input:?}");
        let err = round_trip(&t.policy, &action, &label);
        assert!(err <= export::TOLERANCE, "{label}: max |onnx − workbench| = {err:e}");
    }
}

#[test]
fn a_normalised_velocity_policy_round_trips_through_tract() {
    let mut task = tasks::TaskParams::named("velocity");
    task.options = "episode_s = 0.2".parse().unwrap();
    let cfg = PpoConfig { n_envs: 2, n_steps: 12, ..PpoConfig::robotics() };
    let (method, _) = Method::new("lipsnet_l2c2", MethodParams::paper(Family::Velocity)).unwrap();
    let mut t = Trainer::new(&task, cfg, method, 5).unwrap();
    t.run(3 * 24, &mut |_, _| Ok(())).unwrap();
    let norm = t.policy.obs_norm.as_ref().expect("the robotics preset normalises observations");
    // Statistics far from (0, 1), so an export that dropped the normaliser would fail.
    assert!(norm.count > 0 && norm.mean.iter().any(|m| m.abs() > 0.1), "{:?}", norm.mean);
    let action = t.env.spec().action.clone();
    let err = round_trip(&t.policy, &action, "velocity lipsnet_l2c2");
    assert!(err <= export::TOLERANCE, "velocity: max |onnx − workbench| = {err:e}");
}

#[test]
fn export_of_a_run_directory_checks_itself_and_reports() {
    let tmp = tempfile::tempdir().unwrap();
    let run = tmp.path().join("run");
    let cfg = workbench::config::TrainConfig {
        method: "lipsnet_l2c2".into(),
        total_timesteps: 256,
        eval_episodes: 1,
        ppo: PpoConfig { n_steps: 128, batch_size: 64, ..PpoConfig::default() },
        ..Default::default()
    };
    workbench::run::train(&cfg, &run, false).unwrap();
    let out = tmp.path().join("policy.onnx");
    let report = export::export(&run, &out, PROBES).unwrap();
    assert!(out.exists() && !out.with_extension("onnx.partial").exists());
    assert_eq!((report.obs_dim, report.act_dim, report.checked), (3, 1, PROBES));
    assert!(report.max_abs_error.unwrap() <= export::TOLERANCE, "{report:?}");
    // Not a run directory: a clear error, and nothing written.
    let missing = tmp.path().join("nothing.onnx");
    let err = export::export(tmp.path(), &missing, PROBES).unwrap_err();
    assert!(format!("{err:#}").contains("not a run directory"), "{err:#}");
    assert!(!missing.exists());
}
