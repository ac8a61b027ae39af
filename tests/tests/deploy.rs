//! `deploy`: each held-out perturbation alone changes the rollout, the deployment differs from
//! `eval` and is reproducible by seed, and bad settings are clear errors.

use methods::Method;
use tasks::TaskParams;
use workbench::deploy::{self, DeployConfig};
use workbench::eval;
use workbench::policy::Policy;
use workbench::ppo::{PpoConfig, Trainer};

fn velocity() -> TaskParams {
    TaskParams::named("velocity")
}

/// An untrained velocity policy (its actions are small but state-dependent, which is all the
/// comparisons need).
fn policy() -> Policy {
    let cfg = PpoConfig { n_envs: 1, n_steps: 4, value_hidden: vec![32], ..PpoConfig::robotics() };
    Trainer::new(&velocity(), cfg, Method::vanilla(), 5).unwrap().policy
}

/// Actions and rewards of every step of every episode.
fn trace(eps: &[eval::Episode]) -> Vec<(Vec<Vec<f64>>, Vec<f64>)> {
    eps.iter().map(|e| (e.actions.clone(), e.rewards.clone())).collect()
}

fn short(cfg: DeployConfig) -> DeployConfig {
    DeployConfig { duration_s: 3.0, push_at_s: [0.5, 1.0], ..cfg }
}

#[test]
fn each_perturbation_alone_changes_the_rollout() {
    let p = policy();
    let run = |cfg: DeployConfig| trace(&deploy::run(&p, &velocity(), &short(cfg), 0, 2, false).unwrap().1);
    let none = run(DeployConfig::none());
    assert_eq!(none[0].0.len(), 150, "3 s at 50 Hz without a fall");
    let on = DeployConfig::default();
    let alone: [(&str, DeployConfig); 6] = [
        ("latency", DeployConfig { latency_steps: on.latency_steps, ..DeployConfig::none() }),
        ("motor speed limit", DeployConfig { motor_max_speed: on.motor_max_speed, ..DeployConfig::none() }),
        ("sensor noise", DeployConfig { sensor_noise_scale: on.sensor_noise_scale, ..DeployConfig::none() }),
        ("friction", DeployConfig { friction: on.friction, ..DeployConfig::none() }),
        ("mass", DeployConfig { mass_scale: on.mass_scale, ..DeployConfig::none() }),
        ("push", DeployConfig { push_velocity: on.push_velocity, ..DeployConfig::none() }),
    ];
    for (name, cfg) in alone {
        assert_ne!(run(cfg), none, "{name} alone left the rollout unchanged");
    }
}

#[test]
fn deploy_differs_from_eval_and_repeats_by_seed() {
    let p = policy();
    let cfg = DeployConfig::default();
    let both = deploy::evaluate(&p, &velocity(), &cfg, 3, 4).unwrap();
    assert_eq!(both, deploy::evaluate(&p, &velocity(), &cfg, 3, 4).unwrap(), "same seed, same deployment");
    let (a, nominal) = (both.held_out, both.nominal);
    assert_ne!(a.returns, nominal.returns, "held-out dynamics change the same episodes");
    assert_eq!(nominal.lengths, vec![300; 4], "the baseline runs the same 6 s");
    let other = deploy::evaluate(&p, &velocity(), &cfg, 4, 4).unwrap().held_out;
    assert_ne!(a.returns, other.returns, "another seed, other episodes");
    assert!(a.lengths.iter().all(|l| *l <= 300), "6-second trajectories: {:?}", a.lengths);
    let e = eval::evaluate(&p, &velocity(), 3, 4).unwrap();
    assert_ne!(a.returns, e.returns);
    // Even with no perturbation the deployment's episodes are not eval's (own seeds, 6 s).
    let quiet = deploy::evaluate(&p, &velocity(), &DeployConfig::none(), 3, 4).unwrap().held_out;
    assert_ne!(quiet.returns, e.returns);
}

#[test]
fn bad_deployments_are_clear_errors() {
    let p = policy();
    let err =
        deploy::run(&p, &TaskParams::named("ant"), &DeployConfig::default(), 0, 1, false).unwrap_err().to_string();
    assert!(err.contains("robot task") && err.contains("eval"), "{err}");
    let bad = DeployConfig { latency_steps: [2, 1], ..DeployConfig::default() };
    let err = deploy::run(&p, &velocity(), &bad, 0, 1, false).unwrap_err().to_string();
    assert!(err.contains("deploy.latency_steps"), "{err}");
    let err = workbench::config::override_deploy(&DeployConfig::default(), &["deploy.fricton=[1.0,1.0]".into()])
        .unwrap_err()
        .to_string();
    assert!(err.contains("fricton"), "{err}");
    let err =
        workbench::config::override_deploy(&DeployConfig::default(), &["task.x=1".into()]).unwrap_err().to_string();
    assert!(err.contains("deploy.<key>"), "{err}");
}

#[test]
fn a_robot_sweep_cell_is_deployed_and_reported() {
    let tmp = tempfile::tempdir().unwrap();
    let overrides: Vec<String> = [
        "task=\"velocity\"",
        "task.episode_s=0.5",
        "total_timesteps=1",
        "eval_episodes=2",
        "ppo.n_envs=2",
        "deploy.duration_s=0.5",
    ]
    .map(String::from)
    .to_vec();
    let cfg = workbench::config::TrainConfig::resolve(None, &overrides).unwrap();
    let cell = tmp.path().join("cells/velocity/vanilla/s0");
    workbench::bench::train_cell(&cfg, &cell).unwrap();
    let (cells, missing) = workbench::report::collect(tmp.path()).unwrap();
    assert!(missing.is_empty(), "{missing:?}");
    let deployed = cells[0].deploy.as_ref().expect("deploy.json beside eval.json");
    assert_eq!(deployed.held_out.lengths, vec![25, 25], "0.5 s deployments at 50 Hz");
    assert_eq!(deployed.nominal.lengths, vec![25, 25], "and their baseline");
    let report = workbench::report::build(&cells, vec![], &[], workbench::smoothness::Convention::Paper);
    assert!(report.markdown().contains("velocity: deployment on held-out dynamics"));
}

fn hand() -> TaskParams {
    TaskParams::named("shadow_hand")
}

fn hand_policy() -> Policy {
    let cfg = PpoConfig { n_envs: 1, n_steps: 4, value_hidden: vec![32], ..PpoConfig::robotics() };
    Trainer::new(&hand(), cfg, Method::vanilla(), 5).unwrap().policy
}

/// The hand's own deployment, 1 s long with the push inside it.
fn hand_short(cfg: DeployConfig) -> DeployConfig {
    DeployConfig { duration_s: 1.0, push_at_s: [0.2, 0.5], ..cfg }
}

#[test]
fn the_hand_deploys_with_perturbations_that_fit_it() {
    // A hand run's config takes the hand's [deploy], not the Go1's.
    let cfg = workbench::config::TrainConfig::resolve(None, &["task=\"shadow_hand\"".into()]).unwrap();
    let on = tasks::shadow_hand::deploy_defaults();
    assert_eq!(cfg.deploy, on);
    assert_eq!(on.motor_max_speed, 0.0, "position servos: no motor curve");
    let velocity_cfg = workbench::config::TrainConfig::resolve(None, &["task=\"velocity\"".into()]).unwrap();
    assert_eq!(velocity_cfg.deploy, DeployConfig::default(), "the Go1's set is unchanged");

    let p = hand_policy();
    let run = |cfg: DeployConfig| trace(&deploy::run(&p, &hand(), &hand_short(cfg), 0, 2, false).unwrap().1);
    let none = run(DeployConfig { motor_max_speed: 0.0, ..DeployConfig::none() });
    assert_eq!(none[0].0.len(), 60, "1 s at 60 Hz");
    let quiet = DeployConfig::none();
    let alone: [(&str, DeployConfig); 5] = [
        ("latency", DeployConfig { latency_steps: on.latency_steps, ..quiet.clone() }),
        ("sensor noise", DeployConfig { sensor_noise_scale: on.sensor_noise_scale, ..quiet.clone() }),
        ("cube friction", DeployConfig { friction: on.friction, ..quiet.clone() }),
        ("mass", DeployConfig { mass_scale: on.mass_scale, ..quiet.clone() }),
        ("push", DeployConfig { push_velocity: on.push_velocity, ..quiet.clone() }),
    ];
    for (name, cfg) in alone {
        assert_ne!(run(cfg), none, "{name} alone left the hand's rollout unchanged");
    }
    let both = deploy::evaluate(&p, &hand(), &hand_short(on), 1, 2).unwrap();
    assert_eq!(both.nominal.lengths.len(), 2);
    assert_ne!(both.held_out.returns, both.nominal.returns);

    // The Go1's set on the hand (a run from before the hand had its own) names the field and
    // the way out.
    let err = deploy::run(&p, &hand(), &DeployConfig::default(), 0, 1, false).unwrap_err().to_string();
    assert!(err.contains("deploy.motor_max_speed") && err.contains("--task-defaults"), "{err}");
}

#[test]
fn a_push_kicks_the_hands_cube_not_its_wrist() {
    use tasks::Task;
    // Only the push on, strong, at the first step.
    let kick = DeployConfig { push_velocity: [1.0, 1.0], push_at_s: [0.0, 0.0], ..DeployConfig::none() };
    let quiet = DeployConfig { push_velocity: [0.0, 0.0], ..kick.clone() };
    let cube_after_one_step = |cfg: &DeployConfig| {
        let task = deploy::held_out_task(&hand(), cfg, 0).unwrap();
        let mut hand = tasks::shadow_hand::ShadowHand::from_params(&task).unwrap();
        let mut obs = vec![0.0; hand.spec().obs_dim()];
        hand.reset(Some(7), &mut obs);
        let zero = vec![0.0; hand.spec().action.dim()];
        let before = hand.cube_position();
        hand.step(&zero, &mut obs);
        let after = hand.cube_position();
        (after[0] - before[0]).hypot(after[1] - before[1])
    };
    let (kicked, still) = (cube_after_one_step(&kick), cube_after_one_step(&quiet));
    // 1 m/s for one 1/60 s step moves the cube ~17 mm; a kick of the wrist's hinges would
    // move it by a few.
    assert!(kicked - still > 0.008, "cube moved {kicked} m with the push, {still} m without");
}
