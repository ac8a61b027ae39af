//! The velocity task: reward terms on hand-built states, command sampling, domain
//! randomisation, the saved state, and its configuration errors.

use tasks::velocity::{self, TERMS, Velocity, VelocityConfig};
use tasks::{Task, TaskParams};

fn params(pairs: &str) -> TaskParams {
    let mut p = TaskParams::named("velocity");
    p.options = pairs.parse().unwrap();
    p
}

fn task(pairs: &str) -> Velocity {
    Velocity::from_params(&params(pairs)).unwrap()
}

#[test]
fn reward_terms_match_hand_values() {
    let cmd = [0.5, 0.0, 0.2];
    // ‖(0.5, 0) − (0.3, 0.1)‖² = 0.05 → exp(−0.05 / 0.25)
    assert!((velocity::tracking_lin_vel(cmd, [0.3, 0.1, 9.0], 0.25) - (-0.2f64).exp()).abs() < 1e-12);
    assert!((velocity::tracking_ang_vel(cmd, [9.0, 9.0, 0.7], 0.25) - (-1.0f64).exp()).abs() < 1e-12);
    assert!((velocity::dof_acc(&[1.0, 0.0], &[0.0, 0.5], 0.5) - 5.0).abs() < 1e-12);
    assert!((velocity::action_rate(&[1.0, -1.0], &[0.5, -1.0]) - 0.25).abs() < 1e-12);
    // 0.1 below the lower soft limit, 0.2 above the upper, one inside.
    let soft = [[-1.0, 1.0]; 3];
    assert!((velocity::dof_pos_limits(&[-1.1, 1.2, 0.0], &soft) - 0.3).abs() < 1e-12);
}

#[test]
fn the_task_terms_read_the_right_state() {
    // A hand-built state: the trunk 0.2 m above its feet (nothing touches the floor), level and
    // facing +x, moving with a known twist. qvel's linear part is the world velocity of the
    // trunk origin, its angular part the body-frame rate; the IMU site sits at r from it.
    let mut t = task("domain_randomization = false");
    let mut obs = vec![0f32; velocity::OBS_DIM];
    t.reset(Some(0), &mut obs);
    t.set_command([0.5, 0.0, 0.2]);
    let mut qpos = t.physics().unwrap().qpos().to_vec();
    qpos[2] = 0.6;
    qpos[3..7].copy_from_slice(&[1.0, 0.0, 0.0, 0.0]);
    for j in 0..12 {
        qpos[t.robot().qpos_adr[j]] = t.robot().default_pose[j];
    }
    let (v, w) = ([0.3, 0.1, 0.2], [0.5, -0.4, 0.7]);
    let mut qvel = vec![0.0; 18];
    qvel[..3].copy_from_slice(&v);
    qvel[3..6].copy_from_slice(&w);
    t.set_state(&qpos, &qvel);
    let r = [-0.01592, -0.06659, -0.00617];
    let v_imu = [v[0] + w[1] * r[2] - w[2] * r[1], v[1] + w[2] * r[0] - w[0] * r[2], v[2] + w[0] * r[1] - w[1] * r[0]];
    let b = t.base_state();
    for k in 0..3 {
        assert!((b.lin_vel[k] - v_imu[k]).abs() < 1e-9, "velocimeter {:?} vs v + ω×r {v_imu:?}", b.lin_vel);
        assert!((b.ang_vel[k] - w[k]).abs() < 1e-9, "gyro {:?}", b.ang_vel);
    }
    assert!((b.gravity[2] + 1.0).abs() < 1e-12 && b.gravity[0].abs() < 1e-12, "level: gravity {:?}", b.gravity);
    let action = [0.1f32; 12];
    let raw = t.raw_terms(&action, false, false);
    let term = |name: &str| raw[TERMS.iter().position(|t| *t == name).unwrap()];
    let e_lin = (0.5 - v_imu[0]).powi(2) + (0.0 - v_imu[1]).powi(2);
    assert!((term("tracking_lin_vel") - (-e_lin / 0.25).exp()).abs() < 1e-12);
    assert!((term("tracking_ang_vel") - (-(0.2f64 - 0.7).powi(2) / 0.25).exp()).abs() < 1e-12);
    assert!((term("lin_vel_z") - v_imu[2].powi(2)).abs() < 1e-12);
    assert!((term("ang_vel_xy") - (0.25 + 0.16)).abs() < 1e-12);
    assert!(term("orientation").abs() < 1e-20, "level trunk");
    // Last action is zero after reset: Σ 0.1² over 12 joints.
    assert!((term("action_rate") - 0.12).abs() < 1e-6);
    assert_eq!((term("collision"), term("termination"), term("dof_pos_limits")), (0.0, 0.0, 0.0));
    // Torques are those of the last substep (none yet after a reset).
    assert_eq!(term("torques"), 0.0);
}

#[test]
fn feet_air_time_pays_on_first_contact_only_while_commanded() {
    let (mut air, mut last) = ([0.0; 4], [true; 4]);
    let dt = 0.02;
    // Foot 0 swings for 40 steps (0.8 s), then lands: paid 0.8 + dt (legged_gym adds dt
    // before paying) − 0.5 on landing, nothing before or after.
    let mut total = 0.0;
    for _ in 0..40 {
        total += velocity::feet_air_time(&mut air, &mut last, [false, true, true, true], dt, 0.5, true);
    }
    assert_eq!(total, 0.0, "no reward in the air");
    let landing = velocity::feet_air_time(&mut air, &mut last, [true; 4], dt, 0.5, true);
    // The first airborne step is still filtered by the last contact, so air time starts one
    // step late: 39 steps of air plus the landing step's dt.
    assert!((landing - (40.0 * dt - 0.5)).abs() < 1e-9, "{landing}");
    assert_eq!(velocity::feet_air_time(&mut air, &mut last, [true; 4], dt, 0.5, true), 0.0);
    // Without a planar command nothing is paid.
    let (mut air, mut last) = ([0.3; 4], [false; 4]);
    assert_eq!(velocity::feet_air_time(&mut air, &mut last, [true; 4], dt, 0.5, false), 0.0);
}

#[test]
fn the_sum_is_clipped_at_zero_before_the_termination_term() {
    let scales = velocity::RewardScales { termination: -1.0, ..Default::default() }.table();
    let mut raw = [0.0; 12];
    raw[2] = 10.0; // lin_vel_z² = 10 → −2 · 10 · dt
    raw[11] = 1.0;
    let (w, total) = velocity::weigh(&raw, &scales, 0.02, true);
    assert!((w[2] + 0.4).abs() < 1e-12);
    assert!((total + 0.02).abs() < 1e-12, "clip to 0, then the termination term: {total}");
    let (_, unclipped) = velocity::weigh(&raw, &scales, 0.02, false);
    assert!((unclipped + 0.42).abs() < 1e-12);
    assert_eq!(TERMS.len(), 12);
    assert_eq!(scales[TERMS.iter().position(|t| *t == "action_rate").unwrap()], 0.0, "the paper drops it");
}

#[test]
fn commands_follow_their_distribution() {
    let mut t = task("commands = { lin_vel_x = [0.0, 1.0], lin_vel_y = [0.0, 0.0], ang_vel_yaw = [-0.5, 0.5] }");
    let mut obs = vec![0f32; velocity::OBS_DIM];
    let (mut xs, mut yaws, mut zeroed) = (Vec::new(), Vec::new(), 0);
    for seed in 0..2000 {
        t.reset(Some(seed), &mut obs);
        let c = t.command();
        assert!((0.0..1.0).contains(&c[0]) && c[1] == 0.0 && (-0.5..0.5).contains(&c[2]), "{c:?}");
        if c[0] == 0.0 {
            zeroed += 1;
        } else {
            xs.push(c[0]);
        }
        yaws.push(c[2]);
        // The observation carries the scaled command.
        assert_eq!(obs[9..12], [(2.0 * c[0]) as f32, 0.0, (0.25 * c[2]) as f32]);
    }
    // vx ≤ 0.2 is zeroed: 20 % of U(0, 1); the rest is U(0.2, 1) with mean 0.6.
    let frac = zeroed as f64 / 2000.0;
    assert!((frac - 0.2).abs() < 0.03, "zeroed fraction {frac}");
    let mean = xs.iter().sum::<f64>() / xs.len() as f64;
    assert!((mean - 0.6).abs() < 0.02, "mean vx {mean}");
    let yaw_mean = yaws.iter().sum::<f64>() / yaws.len() as f64;
    let yaw_var = yaws.iter().map(|y| (y - yaw_mean).powi(2)).sum::<f64>() / yaws.len() as f64;
    assert!(yaw_mean.abs() < 0.02 && (yaw_var - 1.0 / 12.0).abs() < 0.01, "yaw {yaw_mean} {yaw_var}");
    // Resampled after resample_s: a 0.1 s period gives a new command within 5 steps.
    let mut t = task("commands = { resample_s = 0.1 }");
    t.reset(Some(3), &mut obs);
    let first = t.command();
    for _ in 0..5 {
        t.step(&[0.0; 12], &mut obs);
    }
    assert_ne!(t.command(), first);
}

#[test]
fn dr_draws_stay_in_range_are_reproducible_and_differ_between_envs() {
    let cfg = VelocityConfig::default().domain_randomization;
    let mut obs = vec![0f32; velocity::OBS_DIM];
    let draws = |seed: u64| {
        let mut t = task("");
        t.reset(Some(seed), &mut obs.clone());
        t.randomization()
    };
    let a = draws(1);
    assert_eq!(a, draws(1), "same seed, same draw");
    assert_ne!(a, draws(2), "two envs draw differently");
    let (mut masses, mut frictions) = (Vec::new(), Vec::new());
    for seed in 0..200 {
        for (name, v) in draws(seed) {
            let [lo, hi] = match name.split('/').next().unwrap() {
                "friction" => {
                    frictions.push(v);
                    cfg.friction
                }
                "mass_scale" => {
                    masses.push(v);
                    cfg.mass_scale
                }
                "kp_scale" => cfg.kp_scale,
                "kd_scale" => cfg.kd_scale,
                other => panic!("unexpected draw {other}"),
            };
            assert!((lo..=hi).contains(&v), "{name} = {v} outside [{lo}, {hi}]");
        }
    }
    // The draws spread over their ranges, not a constant.
    let spread = |x: &[f64]| x.iter().cloned().fold(f64::MIN, f64::max) - x.iter().cloned().fold(f64::MAX, f64::min);
    assert!(spread(&frictions) > 1.0 && spread(&masses) > 0.08);
    // The draw reaches the model copy: the trunk mass follows its scale.
    let mut t = task("");
    t.reset(Some(5), &mut obs);
    let scale = t.randomization().into_iter().find(|(n, _)| n == "mass_scale/trunk").unwrap().1;
    let model = t.physics().unwrap().model();
    let trunk = model.name_to_id(mujoco_rs::prelude::MjtObjBase::mjOBJ_BODY, "trunk").unwrap();
    assert!((model.body_mass()[trunk] - 5.204 * scale).abs() < 1e-9);
    // Off: no draws and the nominal model, and the observation is noise-free (two resets of
    // the same seed and state give the same observation either way; with DR off the joint
    // angle entries are exactly q − q0).
    let mut off = task("domain_randomization = false");
    off.reset(Some(5), &mut obs);
    assert!(off.randomization().is_empty());
    let model = off.physics().unwrap().model();
    assert!((model.body_mass()[trunk] - 5.204).abs() < 1e-9);
    let q = off.robot().joint_pos(0) - off.robot().default_pose[0];
    assert_eq!(obs[12], q as f32);
}

#[test]
fn saved_state_resumes_bitwise_mid_episode() {
    let run = |t: &mut Velocity, steps: usize, obs: &mut Vec<f32>| -> Vec<(Vec<f32>, f64)> {
        (0..steps)
            .map(|k| {
                let a: Vec<f32> = (0..12).map(|j| ((k * 7 + j) as f32 * 0.37).sin() * 0.5).collect();
                let r = t.step(&a, obs);
                if r.done() {
                    t.reset(None, obs);
                }
                (obs.clone(), r.reward)
            })
            .collect()
    };
    let mut a = task("actuation = { latency_steps = 1 }");
    let mut obs = vec![0f32; velocity::OBS_DIM];
    a.reset(Some(11), &mut obs);
    run(&mut a, 37, &mut obs);
    let saved = a.save_state();
    let mut obs_b = obs.clone();
    let tail_a = run(&mut a, 60, &mut obs);
    let mut b = task("actuation = { latency_steps = 1 }");
    b.reset(Some(999), &mut [0f32; velocity::OBS_DIM]);
    b.load_state(&saved).unwrap();
    let tail_b = run(&mut b, 60, &mut obs_b);
    assert_eq!(tail_a, tail_b);
}

#[test]
fn bad_task_keys_are_named() {
    let err = Velocity::from_params(&params("domain_randomisation = false")).err().unwrap().to_string();
    assert!(err.contains("domain_randomisation"), "{err}");
    let err = Velocity::from_params(&params("commands = { lin_vel_z = [0.0, 1.0] }")).err().unwrap().to_string();
    assert!(err.contains("lin_vel_z"), "{err}");
    let err =
        Velocity::from_params(&params("domain_randomization = { frictoin = [0.1, 1.0] }")).err().unwrap().to_string();
    assert!(err.contains("frictoin"), "{err}");
    let err = Velocity::from_params(&params("actuation = { ctrl_dt = 0.021 }")).err().unwrap().to_string();
    assert!(err.contains("ctrl_dt"), "{err}");
    let err = tasks::make_with(&params("x = 1")).err().unwrap().to_string();
    assert!(err.contains("`x`") || err.contains("x"), "{err}");
    let mut ant = TaskParams::named("ant");
    ant.options.insert("speed".into(), toml::Value::Float(1.0));
    assert!(tasks::make_with(&ant).err().unwrap().to_string().contains("task.speed"));
}

#[test]
fn standing_still_with_zero_actions_keeps_the_trunk_up() {
    let mut t = task("domain_randomization = false\nreset_joint_scale = [1.0, 1.0]\nreset_base_vel = 0.0");
    let mut obs = vec![0f32; velocity::OBS_DIM];
    t.reset(Some(0), &mut obs);
    let trunk = t.physics().unwrap().model().name_to_id(mujoco_rs::prelude::MjtObjBase::mjOBJ_BODY, "trunk").unwrap();
    let mut heights = Vec::new();
    for _ in 0..100 {
        let r = t.step(&[0.0; 12], &mut obs);
        assert!(!r.terminated, "fell while standing");
        heights.push(t.physics().unwrap().xpos()[trunk][2]);
    }
    let settled = &heights[25..];
    let (lo, hi) = settled.iter().fold((f64::MAX, f64::MIN), |(a, b), h| (a.min(*h), b.max(*h)));
    // kp 35 sags below the 0.278 m keyframe to ~0.237 m (the knees carry ~5 N·m each); the
    // policy's actions make up for it.
    assert!(hi - lo < 0.01 && lo > 0.22, "trunk height {lo}..{hi}");
    let m = t.episode_metrics();
    assert_eq!(m.iter().find(|(n, _)| *n == "fall").unwrap().1, 0.0);
}

#[test]
fn the_root_com_offset_is_drawn_into_the_model_when_asked_for() {
    let mut obs = vec![0f32; velocity::OBS_DIM];
    let base = task("domain_randomization = false");
    let trunk =
        base.physics().unwrap().model().name_to_id(mujoco_rs::prelude::MjtObjBase::mjOBJ_BODY, "trunk").unwrap();
    let nominal = base.physics().unwrap().model().body_ipos()[trunk];
    let mut t = task("domain_randomization = { com_offset = 0.05 }");
    for seed in 0..20 {
        t.reset(Some(seed), &mut obs);
        let draw = t.randomization();
        let ipos = t.physics().unwrap().model().body_ipos()[trunk];
        for (k, axis) in ["x", "y", "z"].iter().enumerate() {
            let c = draw.iter().find(|(n, _)| *n == format!("com_offset/{axis}")).expect("drawn").1;
            assert!(c.abs() <= 0.05, "{axis} offset {c}");
            assert!((ipos[k] - nominal[k] - c).abs() < 1e-12, "the model's COM follows the draw");
        }
    }
    // Off by default (the paper randomises no COM): no such draw and the model's COM.
    let mut d = task("");
    d.reset(Some(1), &mut obs);
    assert!(!d.randomization().iter().any(|(n, _)| n.starts_with("com_offset")));
    assert_eq!(d.physics().unwrap().model().body_ipos()[trunk], nominal);
}
