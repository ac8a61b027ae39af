//! models/go1.xml against its fact table (docs/tasks.md §2.1), and two physical checks: the home
//! pose holds under legged_gym-style explicit PD, and an unpowered robot collapses onto the
//! floor (so the contact sensors are shown to fire).

use std::sync::Arc;

use mujoco_rs::prelude::*;
use tasks::mujoco_env::Physics;
use tasks::robot::{ActuationConfig, DomainRandomization, Robot};

const LEGS: [&str; 4] = ["FR", "FL", "RR", "RL"];
/// Home joint angles (abduction, thigh, calf) per leg, legged_gym signs (right legs −0.1).
const HOME: [[f64; 3]; 4] = [[-0.1, 0.9, -1.8], [0.1, 0.9, -1.8], [-0.1, 0.9, -1.8], [0.1, 0.9, -1.8]];
const TORQUE: [f64; 3] = [23.7, 23.7, 35.55];

fn model() -> Arc<MjModel> {
    let xml = tasks::mujoco_env::model_xml("go1").expect("go1 is registered in MODELS");
    Arc::new(MjModel::from_xml_string(xml).expect("go1.xml compiles"))
}

fn id(m: &MjModel, kind: MjtObjBase, name: &str) -> usize {
    m.name_to_id(kind, name).unwrap_or_else(|| panic!("go1.xml has no {kind:?} named '{name}'"))
}

/// The values of a named sensor.
fn sensor<'a>(d: &'a Physics, name: &str) -> &'a [f64] {
    let m = d.model();
    let s = id(m, MjtObjBase::mjOBJ_SENSOR, name);
    let adr = m.sensor_adr()[s] as usize;
    &d.sensordata()[adr..adr + m.sensor_dim()[s] as usize]
}

fn home_key(m: &MjModel) -> usize {
    id(m, MjtObjBase::mjOBJ_KEY, "home")
}

fn rot_x(a: f64, v: [f64; 3]) -> [f64; 3] {
    let (s, c) = a.sin_cos();
    [v[0], c * v[1] - s * v[2], s * v[1] + c * v[2]]
}

fn rot_y(a: f64, v: [f64; 3]) -> [f64; 3] {
    let (s, c) = a.sin_cos();
    [c * v[0] + s * v[2], v[1], -s * v[0] + c * v[2]]
}

fn add(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

#[test]
fn go1_matches_its_fact_table() {
    let m = model();
    let f = m.ffi();
    assert_eq!((f.nq, f.nv, f.nu), (19, 18, 12), "nq, nv, nu");
    let total: f64 = m.body_mass().iter().sum();
    assert!((total - 12.743).abs() < 1e-3, "total mass {total}");
    assert!((m.body_subtreemass()[0] - total).abs() < 1e-12, "world subtree mass {}", m.body_subtreemass()[0]);
    let trunk = id(&m, MjtObjBase::mjOBJ_BODY, "trunk");
    assert!((m.body_mass()[trunk] - 5.204).abs() < 1e-12, "trunk mass {}", m.body_mass()[trunk]);
    for (name, mass) in [("hip", 0.68), ("thigh", 1.009), ("calf", 0.195862)] {
        for leg in LEGS {
            let b = id(&m, MjtObjBase::mjOBJ_BODY, &format!("{leg}_{name}"));
            assert!((m.body_mass()[b] - mass).abs() < 1e-12, "{leg}_{name} mass {}", m.body_mass()[b]);
        }
    }

    // The free joint comes first; then the hinges in leg order, with one actuator each.
    assert_eq!(id(&m, MjtObjBase::mjOBJ_JOINT, "root"), 0);
    assert_eq!(m.jnt_type()[0], MjtJoint::mjJNT_FREE);
    for (l, leg) in LEGS.iter().enumerate() {
        for (k, part) in ["hip", "thigh", "calf"].iter().enumerate() {
            let j = id(&m, MjtObjBase::mjOBJ_JOINT, &format!("{leg}_{part}_joint"));
            assert_eq!(j, 1 + 3 * l + k, "{leg}_{part}_joint order");
            assert_eq!(m.jnt_qposadr()[j] as usize, 7 + 3 * l + k);
            let a = id(&m, MjtObjBase::mjOBJ_ACTUATOR, &format!("{leg}_{part}"));
            assert_eq!(a, 3 * l + k, "actuator {leg}_{part} order");
            assert_eq!(m.actuator_trnid()[a][0] as usize, j, "actuator {leg}_{part} drives its joint");
            assert_eq!(m.actuator_gear()[a][0], 1.0);
            assert_eq!(m.actuator_ctrlrange()[a], [-TORQUE[k], TORQUE[k]], "{leg}_{part} torque limit");
            assert!(m.actuator_ctrllimited()[a], "{leg}_{part} ctrllimited");
            assert_eq!(m.dof_damping()[m.jnt_dofadr()[j] as usize], 0.0, "kd lives in Rust");
        }
    }
    let range = |name: &str| m.jnt_range()[id(&m, MjtObjBase::mjOBJ_JOINT, name)];
    assert_eq!(range("FR_hip_joint"), [-0.863, 0.863]);
    assert_eq!(range("FR_thigh_joint"), [-0.686, 4.501]);
    assert_eq!(range("FR_calf_joint"), [-2.818, -0.888]);

    // Home keyframe.
    let key = home_key(&m);
    let nq = f.nq as usize;
    let qpos = &m.key_qpos()[key * nq..(key + 1) * nq];
    let mut expect = vec![0.0, 0.0, 0.278, 1.0, 0.0, 0.0, 0.0];
    expect.extend(HOME.iter().flatten());
    assert_eq!(qpos, &expect[..], "home qpos");
    assert!(m.key_ctrl()[key * 12..(key + 1) * 12].iter().all(|c| *c == 0.0), "home ctrl is zero");

    // Every name other code depends on.
    let mut geoms = vec!["floor".to_string(), "trunk_box".to_string()];
    let mut sites = vec!["imu".to_string()];
    let mut sensors: Vec<String> =
        ["gyro", "local_linvel", "accelerometer", "upvector", "global_linvel", "global_angvel", "trunk_contact"]
            .map(String::from)
            .to_vec();
    for leg in LEGS {
        geoms.extend([format!("{leg}_foot"), format!("{leg}_thigh_geom"), format!("{leg}_calf_geom")]);
        sites.push(format!("{leg}_foot_site"));
        sensors.extend([format!("{leg}_foot_contact"), format!("{leg}_thigh_contact"), format!("{leg}_calf_contact")]);
    }
    for g in &geoms {
        id(&m, MjtObjBase::mjOBJ_GEOM, g);
    }
    for s in &sites {
        id(&m, MjtObjBase::mjOBJ_SITE, s);
    }
    for s in &sensors {
        id(&m, MjtObjBase::mjOBJ_SENSOR, s);
    }
    let floor = id(&m, MjtObjBase::mjOBJ_GEOM, "floor");
    assert_eq!(m.geom_priority()[floor], 1, "floor friction must win");
    assert_eq!(m.geom_friction()[floor][0], 1.0);
    for leg in LEGS {
        let foot = id(&m, MjtObjBase::mjOBJ_GEOM, &format!("{leg}_foot"));
        assert_eq!(m.geom_size()[foot][0], 0.023, "{leg} foot radius");
    }

    // Foot sites at home against forward kinematics by hand.
    let mut d = MjData::new(m.clone());
    d.reset_keyframe(key).unwrap();
    d.forward();
    let hips = [[0.1881, -0.04675, 0.0], [0.1881, 0.04675, 0.0], [-0.1881, -0.04675, 0.0], [-0.1881, 0.04675, 0.0]];
    for (l, leg) in LEGS.iter().enumerate() {
        let [abd, thigh, calf] = HOME[l];
        let side = if l % 2 == 0 { -0.08 } else { 0.08 };
        // In the thigh frame: knee at (0,0,-0.213), foot 0.213 further along the calf.
        let in_thigh = add([0.0, 0.0, -0.213], rot_y(calf, [0.0, 0.0, -0.213]));
        let in_hip = add([0.0, side, 0.0], rot_y(thigh, in_thigh));
        let in_trunk = add(hips[l], rot_x(abd, in_hip));
        let world = add([0.0, 0.0, 0.278], in_trunk); // the trunk is upright at home
        let site = d.site_xpos()[id(&m, MjtObjBase::mjOBJ_SITE, &format!("{leg}_foot_site"))];
        for k in 0..3 {
            assert!((site[k] - world[k]).abs() < 1e-9, "{leg} foot site {site:?} vs FK {world:?}");
        }
    }
}

/// What [`hold`] saw over the 1.5 s after a 0.5 s settle.
struct Hold {
    settled: f64,
    lo: f64,
    hi: f64,
    min_up: f64,
    /// Policy steps after which some foot read no contact.
    foot_off: usize,
    /// Names of the trunk/thigh/calf contact sensors that read found after any step.
    touching: Vec<String>,
}

/// Reset to `home`, then hold it for 2 s with the robot layer's PD (kd 0.5, dt 0.005, four
/// substeps per 50 Hz step, zero actions = the home targets, DR off).
fn hold(kp: f64) -> Hold {
    let m = model();
    assert_eq!(m.opt().timestep, 0.005);
    let actuation = ActuationConfig { kp, kd: 0.5, ..Default::default() };
    let dr = DomainRandomization { enabled: false, ..Default::default() };
    let mut robot = Robot::new("go1", m.clone(), "floor", actuation, dr, 1000).unwrap();
    robot.sim.data.reset_keyframe(home_key(&m)).unwrap();
    robot.sim.data.forward();
    robot.restart();
    let zero = [0.0f32; 12];
    for _ in 0..25 {
        robot.apply(&zero);
    }
    let d = &robot.sim.data;
    let mut h = Hold {
        settled: d.qpos()[2],
        lo: f64::INFINITY,
        hi: f64::NEG_INFINITY,
        min_up: f64::INFINITY,
        foot_off: 0,
        touching: vec![],
    };
    let mut others = vec!["trunk_contact".to_string()];
    for leg in LEGS {
        others.extend([format!("{leg}_thigh_contact"), format!("{leg}_calf_contact")]);
    }
    for _ in 0..75 {
        robot.apply(&zero);
        let d = &robot.sim.data;
        let z = d.qpos()[2];
        (h.lo, h.hi) = (h.lo.min(z), h.hi.max(z));
        h.min_up = h.min_up.min(sensor(d, "upvector")[2]);
        if LEGS.iter().any(|leg| sensor(d, &format!("{leg}_foot_contact"))[0] == 0.0) {
            h.foot_off += 1;
        }
        for s in &others {
            if sensor(d, s)[0] > 0.0 && !h.touching.contains(s) {
                h.touching.push(s.clone());
            }
        }
    }
    assert_eq!(robot.sim.instability_warnings(), 0, "kp {kp}: simulation unstable");
    println!(
        "go1 kp {kp}: settled trunk z {:.4}, range [{:.4}, {:.4}], min upvector z {:.4}, touching {:?}",
        h.settled, h.lo, h.hi, h.min_up, h.touching
    );
    h
}

/// The home pose holds: steady height, upright, on four feet and nothing else. kp 35 (the
/// Playground Go1 Kp): with legged_gym's outward abduction it settles at z ≈ 0.237.
#[test]
fn go1_home_pose_holds_under_pd() {
    let h = hold(35.0);
    let at = format!("(settled trunk z {:.4}, range [{:.4}, {:.4}])", h.settled, h.lo, h.hi);
    assert!(h.hi - h.lo < 0.01, "trunk height not steady {at}");
    assert!(h.min_up > 0.95, "upvector z fell to {} {at}", h.min_up);
    assert_eq!(h.foot_off, 0, "steps with a foot off the floor {at}");
    assert!(h.touching.is_empty(), "{:?} touched the floor {at}", h.touching);
}

/// kp 20 (legged_gym / walk-these-ways Go1 stiffness) holds the pose steadily and upright on
/// four feet, but this crouched home pose (thigh 0.9, calf -1.8) sags to z ≈ 0.19 and the rear
/// knees (the ends of the thigh capsules) rest on the floor; trunk and calves stay clear.
#[test]
fn go1_home_pose_at_kp20_sags_onto_the_rear_knees() {
    let h = hold(20.0);
    let at = format!("(settled trunk z {:.4}, range [{:.4}, {:.4}])", h.settled, h.lo, h.hi);
    assert!(h.hi - h.lo < 0.01, "trunk height not steady {at}");
    assert!(h.min_up > 0.95, "upvector z fell to {} {at}", h.min_up);
    assert_eq!(h.foot_off, 0, "steps with a foot off the floor {at}");
    let allowed = ["RR_thigh_contact", "RL_thigh_contact"];
    assert!(h.touching.iter().all(|s| allowed.contains(&s.as_str())), "{:?} touched the floor {at}", h.touching);
    assert!(h.settled > 0.18, "sagged below 0.18 {at}");
}

/// With zero torque the robot folds onto the floor: the trunk touches it or drops below 0.15,
/// and some trunk/thigh/calf contact sensor fires on the way.
#[test]
fn go1_collapses_without_torque() {
    let m = model();
    let mut d: Physics = MjData::new(Box::new((*m).clone()));
    d.reset_keyframe(home_key(&m)).unwrap();
    d.qpos_mut()[2] = 0.35; // dropped from above the home height
    d.forward();
    let mut others = vec!["trunk_contact".to_string()];
    for leg in LEGS {
        others.extend([format!("{leg}_thigh_contact"), format!("{leg}_calf_contact")]);
    }
    let (mut min_z, mut trunk_hit, mut touched) = (f64::INFINITY, false, vec![]);
    for _ in 0..600 {
        d.step(); // ctrl stays 0: only armature and joint friction resist
        min_z = min_z.min(d.qpos()[2]);
        trunk_hit |= sensor(&d, "trunk_contact")[0] > 0.0;
        for s in &others {
            if sensor(&d, s)[0] > 0.0 && !touched.contains(s) {
                touched.push(s.clone());
            }
        }
    }
    println!("go1 unpowered: min trunk z {min_z:.4}, trunk contact {trunk_hit}, touched {touched:?}");
    assert!(trunk_hit || min_z < 0.15, "no collapse in 3 s: min trunk z {min_z}");
    assert!(!touched.is_empty(), "collapsed to z {min_z} with no trunk/thigh/calf contact");
}
