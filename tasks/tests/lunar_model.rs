//! models/lunar.xml against Box2D's LunarLander numbers (docs/tasks.md §1.4.1): the hull's and legs'
//! mass, centroid and inertia, the leg limits (as the legs' own angles, results/lunar/NOTES.md fix 2)
//! and motors, the contact filtering, and that the leg motors hold the legs at their limits through
//! a landing, like Box2D's stiff-spring motors.

use std::sync::Arc;

use mujoco_rs::prelude::*;

/// The limits the leg motors hold the legs on (right, left).
const REST: [f64; 2] = [0.35, -0.35];

fn model() -> Arc<MjModel> {
    let xml = tasks::mujoco_env::model_xml("lunar").expect("lunar is registered in MODELS");
    Arc::new(MjModel::from_xml_string(xml).expect("lunar.xml compiles"))
}

fn id(m: &MjModel, kind: MjtObjBase, name: &str) -> usize {
    m.name_to_id(kind, name).unwrap_or_else(|| panic!("lunar.xml has no {kind:?} named '{name}'"))
}

#[test]
fn masses_centroid_and_inertia_are_box2d_s() {
    let m = model();
    let hull = id(&m, MjtObjBase::mjOBJ_BODY, "hull");
    // LANDER_POLY: 867 px² / 900 × density 5.
    assert!((m.body_mass()[hull] - 4.816667).abs() < 1e-5, "hull mass {}", m.body_mass()[hull]);
    let com = m.body_ipos()[hull];
    assert!(com[0].abs() < 1e-9 && (com[2] - 0.101307).abs() < 1e-5, "hull centroid {com:?}");
    // Box2D's polar moment about the centroid is the 1 m-deep prism's moment about y.
    let i_yy = in_plane_inertia(&m, hull);
    assert!((i_yy - 0.7839).abs() < 1e-3, "hull I about the centroid {i_yy} (Box2D 0.7839)");
    for leg in ["leg_right", "leg_left"] {
        let b = id(&m, MjtObjBase::mjOBJ_BODY, leg);
        assert!((m.body_mass()[b] - 4.0 * 16.0 / 900.0).abs() < 1e-6, "{leg} mass {}", m.body_mass()[b]);
    }
}

/// The body's inertia about the world y axis through its COM (the plane's normal).
fn in_plane_inertia(m: &MjModel, body: usize) -> f64 {
    let q = m.body_iquat()[body];
    let diag = m.body_inertia()[body];
    // Row 2 (y) of the rotation from the principal frame to the body frame.
    let (w, x, y, z) = (q[0], q[1], q[2], q[3]);
    let r_y = [2.0 * (x * y + w * z), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z - w * x)];
    (0..3).map(|k| r_y[k] * r_y[k] * diag[k]).sum()
}

#[test]
fn legs_limits_motors_and_contact_filtering() {
    let m = model();
    // Box2D's [0.4, 0.9] and [−0.9, −0.4] (docs/tasks.md §1.4.1) count from the joints' reference
    // angles, ∓0.05, found with results/lunar/scripts/legs_rest.py (results/lunar/NOTES.md fix 2).
    for (leg, range) in [("leg_right", [0.35, 0.85]), ("leg_left", [-0.85, -0.35])] {
        let j = id(&m, MjtObjBase::mjOBJ_JOINT, leg);
        assert_eq!(m.jnt_range()[j], range, "{leg} range");
        let a = id(&m, MjtObjBase::mjOBJ_ACTUATOR, leg);
        assert_eq!(m.actuator_forcerange()[a], [-40.0, 40.0], "{leg} motor torque");
        // kv·0.3 must reach the 40 N·m clamp, or the legs creep off their limits.
        assert!(m.actuator_gainprm()[a][0] * 0.3 >= 40.0, "{leg} kv {}", m.actuator_gainprm()[a][0]);
    }
    let (ct, ca) = (m.geom_contype(), m.geom_conaffinity());
    let terrain = id(&m, MjtObjBase::mjOBJ_GEOM, "terrain");
    for g in ["hull", "leg_right", "leg_left"] {
        let g = id(&m, MjtObjBase::mjOBJ_GEOM, g);
        assert!(ct[g] & ca[terrain] != 0, "touches the terrain");
        for other in ["hull", "leg_right", "leg_left"] {
            let o = id(&m, MjtObjBase::mjOBJ_GEOM, other);
            assert!(ct[g] & ca[o] == 0 && ct[o] & ca[g] == 0, "lander parts never collide with each other");
        }
    }
}

#[test]
fn the_leg_motors_hold_the_legs_at_their_limits_on_the_ground() {
    let m = model();
    let mut d = MjData::new(m.clone());
    let key = id(&m, MjtObjBase::mjOBJ_KEY, "home");
    let nq = m.ffi().nq as usize;
    d.qpos_mut().copy_from_slice(&m.key_qpos()[key * nq..(key + 1) * nq]);
    // Dropped from 4.5 m onto the height field, flat at z = 0 until a task writes it.
    d.qpos_mut()[1] = 4.5;
    d.ctrl_mut().copy_from_slice(&[-0.3, 0.3]);
    for _ in 0..2000 {
        d.step();
    }
    let q = d.qpos();
    assert!((q[3] - REST[0]).abs() < 0.05 && (q[4] - REST[1]).abs() < 0.05, "legs at {:?}", &q[3..5]);
    // Standing on both legs, the hull clear: the contact sensors (hull, right, left) say so.
    let s = d.sensordata();
    assert!(s[0] == 0.0 && s[1] > 0.0 && s[2] > 0.0, "contacts hull/right/left {s:?}");
    assert!(q[1] > 0.5, "the hull stays above the ground: origin z {}", q[1]);
}

/// A hard landing on a 15° slope, measured on Box2D (`results/lunar/scripts/slope_drop.py`:
/// Gymnasium's LunarLanderContinuous-v3 with its terrain replaced by the slope, two seconds
/// without gravity so the motors bring the legs onto their limits, then the lander dropped level
/// from 1.2 m above the slope at x = 10, engines off): the impact folds the legs past their
/// limits by at most 0.19 and 0.37 rad (the 40 N·m motors give way), the hull touches, and the
/// lander slides down the slope (tan 15° > the legs' friction 0.14), 6.2 m in 3 s. The model must
/// do the same: the motors' torque limit, not only the joint limits, carries a landing.
#[test]
fn a_hard_landing_on_a_slope_folds_the_legs_as_box2d_s() {
    let m = model();
    let mut sloped = MjModel::clone(&m);
    let slope = 15f64.to_radians().tan();
    let adr = sloped.hfield_adr()[0] as usize;
    let data = &mut sloped.hfield_data_mut()[adr..adr + 22];
    for row in data.chunks_mut(11) {
        for (c, h) in row.iter_mut().enumerate() {
            *h = ((1.0 + 2.0 * c as f64 * slope) / 6.666667) as f32;
        }
    }
    let mut d = MjData::new(Arc::new(sloped));
    let ground = 1.0 + 10.0 * slope;
    d.qpos_mut().copy_from_slice(&[10.0, ground + 1.2, 0.0, REST[0], REST[1]]);
    d.ctrl_mut().copy_from_slice(&[-0.3, 0.3]);
    let (mut fold, mut hull_touched) = ([0.0f64; 2], false);
    for _ in 0..1500 {
        d.step();
        let q = d.qpos();
        fold = [fold[0].max(q[3] - REST[0]), fold[1].max(REST[1] - q[4])];
        hull_touched |= d.sensordata()[0] > 0.0;
    }
    let q = d.qpos();
    println!("15° slope: folds {fold:?} rad (Box2D 0.19, 0.37), hull touched {hull_touched}, slid to x {:.2}", q[0]);
    for (ours, box2d) in fold.iter().zip([0.19, 0.37]) {
        assert!((ours - box2d).abs() < 0.1, "legs fold by {fold:?} rad; Box2D 0.19, 0.37");
    }
    assert!(hull_touched, "the hull touches, as on Box2D");
    assert!((3.0..8.0).contains(&(10.0 - q[0])), "slides {:.2} m down the slope in 3 s (Box2D 6.2)", 10.0 - q[0]);
}
