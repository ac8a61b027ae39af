//! The `shadow_hand` task against IsaacGymEnvs' ShadowHand semantics: the cube rests in the
//! upturned palm, each reward term on hand-built states (the success bonus once per goal), goal
//! resampling by seed, the observation layouts, the action mappings, and bad options by name.

use tasks::rotation::{Quat, quat_mul};
use tasks::shadow_hand::{
    ACT_DIM, GOAL_DROP, GoalRotation, ObsType, ShadowHand, ShadowHandConfig, TERMS, rotation_distance,
};
use tasks::{Task, TaskParams};

fn hand(cfg: ShadowHandConfig) -> ShadowHand {
    ShadowHand::new(cfg).expect("the default hand builds")
}

/// A rotation of `angle` about a unit axis.
fn about(axis: [f64; 3], angle: f64) -> Quat {
    let s = (angle / 2.0).sin();
    [(angle / 2.0).cos(), axis[0] * s, axis[1] * s, axis[2] * s]
}

#[test]
fn the_cube_rests_in_the_upturned_palm_for_two_seconds() {
    // No reset noise; a zero action holds every joint at mid-range, IsaacGym's `scale(0)`.
    let cfg = ShadowHandConfig { reset_position_noise: 0.0, reset_dof_pos_noise: 0.0, ..Default::default() };
    let mut env = hand(cfg);
    for seed in 0..4 {
        env.reset_obs(Some(seed));
        for step in 0..120 {
            let (_, _, terminated, _) = env.step_obs(&[0.0; ACT_DIM]);
            assert!(!terminated, "seed {seed}: the cube fell at step {step}");
        }
        let p = env.cube_position();
        // Resting on the palm and the proximal phalanges (docs/kinematics.md §3.14: z 0.166, whatever
        // the cube's orientation it lies within a cube's size of that).
        assert!(p[2] > 0.14 && p[2] < 0.2, "seed {seed}: cube at {p:?}");
        assert!((p[0] - 1.0).abs() < 0.04 && (p[1] - 0.87).abs() < 0.05, "seed {seed}: cube at {p:?}");
    }
}

#[test]
fn each_reward_term_on_hand_built_states() {
    let cfg = ShadowHandConfig { reset_position_noise: 0.0, reset_dof_pos_noise: 0.0, ..Default::default() };
    let mut env = hand(cfg.clone());
    env.reset_obs(Some(0));
    // Let the cube settle, then give it a goal 0.5 rad away about z.
    for _ in 0..60 {
        env.step_obs(&[0.0; ACT_DIM]);
    }
    let cube = env.cube_orientation();
    env.set_goal(quat_mul(about([0.0, 0.0, 1.0], 0.5), cube));
    let action = [0.1f32; ACT_DIM];
    let (_, reward, terminated, _) = env.step_obs(&action);
    let p = env.cube_position();
    let g = env.goal_position();
    let dist = ((p[0] - g[0]).powi(2) + (p[1] - g[1]).powi(2) + (p[2] - g[2]).powi(2)).sqrt();
    let rot = rotation_distance(env.cube_orientation(), env.goal_orientation());
    assert!((rot - 0.5).abs() < 0.05, "the cube barely turns in one step: {rot}");
    let expected = [-10.0 * dist, 1.0 / (rot + 0.1), -0.0002 * 20.0 * 0.01, 0.0, 0.0];
    let terms: Vec<f64> = env.reward_terms().iter().map(|(_, v)| *v).collect();
    for (i, (got, want)) in terms.iter().zip(expected).enumerate() {
        assert!((got - want).abs() < 1e-6, "{}: {got} vs {want}", TERMS[i]);
    }
    assert!((reward - terms.iter().sum::<f64>()).abs() < 1e-12 && !terminated);
    // The goal position is the spawn lowered by 4 cm.
    assert!((g[2] - (0.2 - GOAL_DROP)).abs() < 1e-12);

    // A goal on the cube's orientation: the bonus fires once, a new goal is drawn, and the
    // next step pays no bonus.
    env.set_goal(env.cube_orientation());
    let before = env.goal_orientation();
    env.step_obs(&[0.0; ACT_DIM]);
    assert_eq!(env.reward_terms()[3], ("reach_goal", 250.0));
    assert_eq!(env.successes(), 1);
    assert_ne!(env.goal_orientation(), before, "a new goal is drawn on success");
    let far = rotation_distance(env.cube_orientation(), env.goal_orientation());
    env.step_obs(&[0.0; ACT_DIM]);
    assert!(far > 0.1, "seed 0's second goal is not already reached ({far})");
    assert_eq!(env.reward_terms()[3], ("reach_goal", 0.0), "the bonus fires once per goal");
    assert_eq!(env.successes(), 1);

    // A cube 0.3 m below the goal has fallen: the fall term and the episode's end.
    let cfg = ShadowHandConfig {
        reward_scales: tasks::shadow_hand::RewardScales { fall: -50.0, ..Default::default() },
        ..cfg
    };
    let mut env = hand(cfg);
    env.reset_obs(Some(1));
    let g = env.goal_position();
    env.set_cube_pose([g[0], g[1], g[2] - 0.3], [1.0, 0.0, 0.0, 0.0]);
    let (_, _, terminated, _) = env.step_obs(&[0.0; ACT_DIM]);
    assert!(terminated, "a fallen cube ends the episode");
    assert_eq!(env.reward_terms()[4], ("fall", -50.0));
    let metrics = env.episode_metrics();
    assert!(metrics.contains(&("fall", 1.0)), "{metrics:?}");
}

#[test]
fn goals_are_resampled_reproducibly_by_seed() {
    let goals = |seed: u64| {
        let mut env = hand(ShadowHandConfig::default());
        env.reset_obs(Some(seed));
        let mut seen = vec![env.goal_orientation()];
        for _ in 0..3 {
            // Put the goal on the cube so that the step succeeds and draws the next one.
            env.set_goal(env.cube_orientation());
            env.step_obs(&[0.0; ACT_DIM]);
            seen.push(env.goal_orientation());
        }
        seen
    };
    let (a, b, c) = (goals(7), goals(7), goals(8));
    assert_eq!(a, b, "the same seed draws the same goals");
    assert_ne!(a, c, "another seed draws others");
    // Each goal is a unit quaternion, `quat(x, πu0)·quat(y, πu1)`.
    for q in &a {
        let n: f64 = q.iter().map(|x| x * x).sum();
        assert!((n - 1.0).abs() < 1e-12);
    }
}

#[test]
fn z_goals_spin_a_flat_cube_about_the_vertical() {
    let cfg = ShadowHandConfig { goal_rotation: GoalRotation::Z, ..Default::default() };
    let mut env = hand(cfg);
    let mut yaws = Vec::new();
    for seed in 0..8 {
        env.reset_obs(Some(seed));
        let g = env.goal_orientation();
        assert!(g[1] == 0.0 && g[2] == 0.0, "seed {seed}: goal {g:?} is not a yaw");
        // q and −q are one rotation: take the half-angle with w ≥ 0, so the yaw is in [−π, π].
        let sign = if g[0] < 0.0 { -1.0 } else { 1.0 };
        yaws.push(2.0 * (sign * g[3]).atan2(sign * g[0]));
        for _ in 0..60 {
            env.step_obs(&[0.0; ACT_DIM]);
        }
        // After a second the cube still lies flat on the cupped palm, within 18° of upright.
        let q = env.cube_orientation();
        let up_z = 1.0 - 2.0 * (q[1] * q[1] + q[2] * q[2]);
        assert!(up_z > 0.95, "seed {seed}: the cube tipped over (up·z = {up_z})");
    }
    // The yaws spread over (−π, π), not one value.
    let spread = yaws.iter().cloned().fold(f64::MIN, f64::max) - yaws.iter().cloned().fold(f64::MAX, f64::min);
    assert!(spread > 3.0, "goal yaws {yaws:?}");
    assert!(yaws.iter().all(|y| y.abs() <= std::f64::consts::PI));
}

#[test]
fn a_goal_range_bounds_each_turn_from_the_last_goal() {
    let range = 0.25;
    let cfg = ShadowHandConfig { goal_rotation: GoalRotation::Z, goal_range: range, ..Default::default() };
    let mut env = hand(cfg);
    let limit = range * std::f64::consts::PI + 1e-9;
    let mut turns = Vec::new();
    for seed in 0..4 {
        env.reset_obs(Some(seed));
        // The first goal is within the range of the spawn yaw, before the cube has moved far.
        let first = rotation_distance(env.cube_orientation(), env.goal_orientation());
        assert!(first <= limit + 0.05, "seed {seed}: first goal {first} rad from the cube");
        for _ in 0..5 {
            let last = env.goal_orientation();
            env.set_goal(env.cube_orientation());
            env.step_obs(&[0.0; ACT_DIM]);
            let next = env.goal_orientation();
            let cube_then = env.cube_orientation();
            // The new goal turns from the reached one (the cube's orientation then), within range.
            let turn = rotation_distance(next, cube_then);
            assert!(turn <= limit + 0.02, "seed {seed}: a goal {turn} rad from the last (limit {limit})");
            assert_ne!(next, last);
            turns.push(turn);
        }
    }
    let mean = turns.iter().sum::<f64>() / turns.len() as f64;
    assert!(mean > 0.2 * limit, "the turns use the range: mean {mean}, limit {limit}");
}

#[test]
fn observation_layouts_are_isaacgym_s() {
    for (obs_type, dim) in
        [(ObsType::Openai, 42), (ObsType::FullNoVel, 77), (ObsType::Full, 157), (ObsType::FullState, 211)]
    {
        let mut env = hand(ShadowHandConfig { obs_type, ..Default::default() });
        assert_eq!(env.spec().obs_dim(), dim, "{obs_type:?}");
        let obs = env.reset_obs(Some(0));
        assert!(obs.iter().all(|x| x.is_finite() && x.abs() <= 5.0), "{obs_type:?} clipped to ±5");
    }
    let mut env = hand(ShadowHandConfig::default());
    let obs = env.reset_obs(Some(3));
    let d = &env.robot().sim.data;
    let (q, ranges) = (d.qpos(), d.model().jnt_range());
    // full_state: unscaled joint angles first…
    for j in 0..24 {
        let [lo, hi] = ranges[j];
        assert!((obs[j] as f64 - (2.0 * q[j] - lo - hi) / (hi - lo)).abs() < 1e-5, "joint {j}");
    }
    // …then velocities 24, forces 24, cube pose at 72, cube velocity, goal pose at 85.
    let cube = env.cube_position();
    assert!((0..3).all(|k| (obs[72 + k] as f64 - cube[k]).abs() < 1e-6));
    let goal = env.goal_orientation();
    assert!((0..4).all(|k| (obs[88 + k] as f64 - goal[k]).abs() < 1e-6), "goal quaternion at 88");
    // The last 20 are the last action.
    let action: Vec<f32> = (0..ACT_DIM).map(|i| (i as f32 / 10.0) - 1.0).collect();
    let (obs, ..) = env.step_obs(&action);
    assert_eq!(&obs[191..], &action[..]);
}

#[test]
fn absolute_and_relative_targets() {
    let mut env = hand(ShadowHandConfig::default());
    env.reset_obs(Some(0));
    env.step_obs(&[1.0; ACT_DIM]);
    let ranges = env.robot().sim.model().actuator_ctrlrange().to_vec();
    for (t, [_, hi]) in env.robot().target.iter().zip(&ranges) {
        assert!((t - hi).abs() < 1e-12, "a = 1 targets the upper limit");
    }
    env.step_obs(&[-3.0; ACT_DIM]);
    for (t, [lo, _]) in env.robot().target.iter().zip(&ranges) {
        assert!((t - lo).abs() < 1e-12, "actions are clipped to -1: the lower limit");
    }
    let mut env = hand(ShadowHandConfig { relative_control: true, ..Default::default() });
    env.reset_obs(Some(0));
    let start = env.robot().target.clone();
    env.step_obs(&[0.0; ACT_DIM]);
    assert_eq!(env.robot().target, start, "relative: a zero action keeps the targets");
    env.step_obs(&[0.5; ACT_DIM]);
    for ((t, s), [lo, hi]) in env.robot().target.iter().zip(&start).zip(&ranges) {
        let want = (s + 20.0 / 60.0 * 0.5).clamp(*lo, *hi);
        assert!((t - want).abs() < 1e-9, "relative: 20 rad/s × dt × a, within the range");
    }
}

#[test]
fn domain_randomisation_draws_on_the_cube_and_the_servos() {
    let options = toml::from_str("domain_randomization = true").unwrap();
    let params = TaskParams { name: "shadow_hand".into(), options };
    let mut env = ShadowHand::from_params(&params).unwrap();
    assert_eq!(env.config().domain_randomization.friction, [0.7, 1.3], "the hand's own ranges, not the Go1's");
    env.reset_obs(Some(5));
    let draws = env.randomization();
    let friction = draws.iter().find(|(n, _)| n == "friction").unwrap().1;
    let m = env.robot().sim.model();
    let cube = m.name_to_id(tasks::mujoco_rs::prelude::MjtObjBase::mjOBJ_GEOM, "object").unwrap();
    assert!((0.7..1.3).contains(&friction) && m.geom_friction()[cube][0] == friction, "the cube's friction is drawn");
    let kp = draws.iter().find(|(n, _)| n == "kp_scale/robot0:A_WRJ1").unwrap().1;
    assert!((m.actuator_gainprm()[0][0] - 5.0 * kp).abs() < 1e-12, "the wrist servo's kp is scaled");
    assert!((m.actuator_biasprm()[0][1] + 5.0 * kp).abs() < 1e-12);
}

#[test]
fn bad_options_are_named() {
    for (toml_text, field) in [
        ("actions_moving_average = 0.0", "actions_moving_average"),
        ("fall_distance = -1.0", "fall_distance"),
        ("obs_type = 'pixels'", "obs_type"),
        ("goal_rotation = 'y'", "goal_rotation"),
        ("goal_range = 1.5", "goal_range"),
        ("goal_range = 0.5", "goal_rotation"),
        ("[actuation]\nkp = 3.0", "kp"),
        ("[domain_randomization]\nfriction = [1.3, 0.7]", "friction"),
        ("sucess_tolerance = 0.2", "sucess_tolerance"),
    ] {
        let options: toml::Table = toml::from_str(toml_text).unwrap();
        let params = TaskParams { name: "shadow_hand".into(), options };
        let err =
            ShadowHand::from_params(&params).err().unwrap_or_else(|| panic!("{toml_text} was accepted")).to_string();
        assert!(err.contains(field), "{toml_text}: {err}");
    }
}
