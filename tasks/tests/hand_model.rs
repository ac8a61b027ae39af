//! models/hand.xml against the Shadow-hand fact tables (docs/kinematics.md §3, docs/tasks.md §3.2): counts,
//! options, every body's inertial and parent, every joint, actuator, coupling tendon, collision
//! geom and contact pair, the qpos0 poses and mass-matrix diagonal; then two physical checks:
//! the cube settles in the upturned palm where §3.14 says (with the J0↔J1 coupling holding), and
//! the mocap goal marker never collides.

use std::sync::Arc;

use mujoco_rs::prelude::*;

fn model() -> Arc<MjModel> {
    let xml = tasks::mujoco_env::model_xml("hand").expect("hand is registered in MODELS");
    Arc::new(MjModel::from_xml_string(xml).expect("hand.xml compiles"))
}

fn id(m: &MjModel, kind: MjtObjBase, name: &str) -> usize {
    m.name_to_id(kind, name).unwrap_or_else(|| panic!("hand.xml has no {kind:?} named '{name}'"))
}

fn r(name: &str) -> String {
    format!("robot0:{name}")
}

fn close(a: &[f64], b: &[f64], tol: f64) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| (x - y).abs() <= tol)
}

fn normalized(q: [f64; 4]) -> [f64; 4] {
    let n = q.iter().map(|x| x * x).sum::<f64>().sqrt();
    q.map(|x| x / n)
}

const KNUCKLE_Q: [f64; 4] = [0.52, 0.854, 0.006, -0.003];
const PROXIMAL_Q: [f64; 4] = [0.707, -0.004, 0.004, 0.707];
const MIDDLE_Q: [f64; 4] = [0.707, 0.0, 0.0, 0.707];
const DISTAL_Q: [f64; 4] = [0.707, -0.003, 0.003, 0.707];
const ID_Q: [f64; 4] = [1.0, 0.0, 0.0, 0.0];
const I5: [f64; 3] = [1e-5; 3];
const I3: [f64; 3] = [1e-3; 3];

/// §3.4: (body, parent, mass, COM in body, file inertial quat (normalised on compile), diaginertia).
type Body = (&'static str, &'static str, f64, [f64; 3], [f64; 4], [f64; 3]);
#[rustfmt::skip]
const BODIES: &[Body] = &[
    ("hand mount", "world", 0.1, [0.0, 0.0, 0.0], ID_Q, I3),
    ("forearm", "hand mount", 4.0, [0.001, -0.002, 0.29], [0.982, -0.016, 0.0, -0.188], [0.01, 0.01, 0.0075]),
    ("wrist", "forearm", 0.3, [0.003, 0.0, 0.016], [0.504, 0.496, 0.495, 0.504], I3),
    ("palm", "wrist", 0.3, [0.006, 0.0, 0.036], [0.716, 0.044, 0.075, 0.693], I3),
    ("ffknuckle", "palm", 0.008, [0.0; 3], KNUCKLE_Q, I5),
    ("ffproximal", "ffknuckle", 0.014, [0.0, 0.0, 0.023], PROXIMAL_Q, I5),
    ("ffmiddle", "ffproximal", 0.012, [0.0, 0.0, 0.011], MIDDLE_Q, I5),
    ("ffdistal", "ffmiddle", 0.01, [0.0, 0.0, 0.015], DISTAL_Q, I5),
    ("mfknuckle", "palm", 0.008, [0.0; 3], KNUCKLE_Q, I5),
    ("mfproximal", "mfknuckle", 0.014, [0.0, 0.0, 0.023], PROXIMAL_Q, I5),
    ("mfmiddle", "mfproximal", 0.012, [0.0, 0.0, 0.012], MIDDLE_Q, I5),
    ("mfdistal", "mfmiddle", 0.01, [0.0, 0.0, 0.015], DISTAL_Q, I5),
    ("rfknuckle", "palm", 0.008, [0.0; 3], KNUCKLE_Q, I5),
    ("rfproximal", "rfknuckle", 0.014, [0.0, 0.0, 0.023], PROXIMAL_Q, I5),
    ("rfmiddle", "rfproximal", 0.012, [0.0, 0.0, 0.012], MIDDLE_Q, I5),
    ("rfdistal", "rfmiddle", 0.01, [0.0, 0.0, 0.015], DISTAL_Q, I5),
    ("lfmetacarpal", "palm", 0.075, [-0.014, 0.001, 0.014], [0.709, -0.092, -0.063, 0.696], I5),
    ("lfknuckle", "lfmetacarpal", 0.008, [0.0; 3], KNUCKLE_Q, I5),
    ("lfproximal", "lfknuckle", 0.014, [0.0, 0.0, 0.023], PROXIMAL_Q, I5),
    ("lfmiddle", "lfproximal", 0.012, [0.0, 0.0, 0.012], MIDDLE_Q, I5),
    ("lfdistal", "lfmiddle", 0.01, [0.0, 0.0, 0.015], DISTAL_Q, I5),
    ("thbase", "palm", 0.01, [0.0; 3], ID_Q, I5),
    ("thproximal", "thbase", 0.016, [0.0, 0.0, 0.017], [0.982, 0.0, 0.001, 0.191], I5),
    ("thhub", "thproximal", 0.002, [0.0; 3], ID_Q, I5),
    ("thmiddle", "thhub", 0.016, [0.0, 0.0, 0.016], [1.0, -0.001, -0.007, 0.003], I5),
    ("thdistal", "thmiddle", 0.016, [0.0, 0.0, 0.016], [0.999, -0.005, -0.047, 0.005], I5),
];

/// §3.5 in qpos order: (joint, body, axis (normalised), range). Wrist damping 0.5 / armature
/// 0.005, all others 0.1 / 0.001; frictionloss 0.001 and limit margin 0.01 everywhere.
#[rustfmt::skip]
const JOINTS: [(&str, &str, [f64; 3], [f64; 2]); 24] = [
    ("WRJ1", "wrist", [0.0, 1.0, 0.0], [-0.489, 0.14]),
    ("WRJ0", "palm", [1.0, 0.0, 0.0], [-0.698, 0.489]),
    ("FFJ3", "ffknuckle", [0.0, 1.0, 0.0], [-0.349, 0.349]),
    ("FFJ2", "ffproximal", [1.0, 0.0, 0.0], [0.0, 1.571]),
    ("FFJ1", "ffmiddle", [1.0, 0.0, 0.0], [0.0, 1.571]),
    ("FFJ0", "ffdistal", [1.0, 0.0, 0.0], [0.0, 1.571]),
    ("MFJ3", "mfknuckle", [0.0, 1.0, 0.0], [-0.349, 0.349]),
    ("MFJ2", "mfproximal", [1.0, 0.0, 0.0], [0.0, 1.571]),
    ("MFJ1", "mfmiddle", [1.0, 0.0, 0.0], [0.0, 1.571]),
    ("MFJ0", "mfdistal", [1.0, 0.0, 0.0], [0.0, 1.571]),
    ("RFJ3", "rfknuckle", [0.0, 1.0, 0.0], [-0.349, 0.349]),
    ("RFJ2", "rfproximal", [1.0, 0.0, 0.0], [0.0, 1.571]),
    ("RFJ1", "rfmiddle", [1.0, 0.0, 0.0], [0.0, 1.571]),
    ("RFJ0", "rfdistal", [1.0, 0.0, 0.0], [0.0, 1.571]),
    ("LFJ4", "lfmetacarpal", [0.570977, 0.0, 0.820966], [0.0, 0.785]),
    ("LFJ3", "lfknuckle", [0.0, 1.0, 0.0], [-0.349, 0.349]),
    ("LFJ2", "lfproximal", [1.0, 0.0, 0.0], [0.0, 1.571]),
    ("LFJ1", "lfmiddle", [1.0, 0.0, 0.0], [0.0, 1.571]),
    ("LFJ0", "lfdistal", [1.0, 0.0, 0.0], [0.0, 1.571]),
    ("THJ4", "thbase", [0.0, 0.0, -1.0], [-1.047, 1.047]),
    ("THJ3", "thproximal", [1.0, 0.0, 0.0], [0.0, 1.222]),
    ("THJ2", "thhub", [1.0, 0.0, 0.0], [-0.209, 0.209]),
    ("THJ1", "thmiddle", [0.0, 1.0, 0.0], [-0.524, 0.524]),
    ("THJ0", "thdistal", [0.0, 1.0, 0.0], [-1.571, 0.0]),
];

/// §3.7 in action order: (joint driven, kp, force limit, ctrlrange).
#[rustfmt::skip]
const ACTUATORS: [(&str, f64, f64, [f64; 2]); 20] = [
    ("WRJ1", 5.0, 4.785, [-0.489, 0.14]),
    ("WRJ0", 5.0, 2.175, [-0.698, 0.489]),
    ("FFJ3", 1.0, 0.9, [-0.349, 0.349]),
    ("FFJ2", 1.0, 0.9, [0.0, 1.571]),
    ("FFJ1", 1.0, 0.7245, [0.0, 1.571]),
    ("MFJ3", 1.0, 0.9, [-0.349, 0.349]),
    ("MFJ2", 1.0, 0.9, [0.0, 1.571]),
    ("MFJ1", 1.0, 0.7245, [0.0, 1.571]),
    ("RFJ3", 1.0, 0.9, [-0.349, 0.349]),
    ("RFJ2", 1.0, 0.9, [0.0, 1.571]),
    ("RFJ1", 1.0, 0.7245, [0.0, 1.571]),
    ("LFJ4", 1.0, 0.9, [0.0, 0.785]),
    ("LFJ3", 1.0, 0.9, [-0.349, 0.349]),
    ("LFJ2", 1.0, 0.9, [0.0, 1.571]),
    ("LFJ1", 1.0, 0.7245, [0.0, 1.571]),
    ("THJ4", 1.0, 2.3722, [-1.047, 1.047]),
    ("THJ3", 1.0, 1.45, [0.0, 1.222]),
    ("THJ2", 1.0, 0.99, [-0.209, 0.209]),
    ("THJ1", 1.0, 0.99, [-0.524, 0.524]),
    ("THJ0", 1.0, 0.81, [-1.571, 0.0]),
];

const FINGERS: [&str; 4] = ["FF", "MF", "RF", "LF"];
const TIPS: [&str; 5] = ["ff", "mf", "rf", "lf", "th"];

/// §3.6, the 12 two-joint tendons per finger: (suffix, coef of J0, coef of J1, range).
const TENDONS: [(&str, f64, f64, [f64; 2]); 3] = [
    ("c", 0.00705, -0.00805, [-0.001, 0.001]),
    ("u", 0.00705, 0.00805, [-0.007, 0.03]),
    ("d", -0.00705, -0.00805, [-0.03, 0.007]),
];

const BOX: MjtGeomBase = MjtGeomBase::mjGEOM_BOX;
const CAP: MjtGeomBase = MjtGeomBase::mjGEOM_CAPSULE;

/// §3.8 (forearm: §3.9's box): (geom, body, type, size, pos in body, condim).
type Geom = (&'static str, &'static str, MjtGeomBase, [f64; 3], [f64; 3], i32);
#[rustfmt::skip]
const GEOMS: &[Geom] = &[
        ("C_forearm", "forearm", BOX, [0.067585, 0.06758, 0.11405], [6.5927e-05, 0.0099422, 0.15409], 3),
        ("C_wrist", "wrist", CAP, [0.015, 0.01, 0.0], [0.0; 3], 3),
        ("C_palm0", "palm", BOX, [0.032, 0.0111, 0.049], [0.011, 0.0, 0.038], 3),
        ("C_palm1", "palm", BOX, [0.011, 0.0111, 0.025], [-0.032, 0.0, 0.014], 3),
        ("C_ffproximal", "ffproximal", CAP, [0.01, 0.0225, 0.0], [0.0, 0.0, 0.0225], 3),
        ("C_ffmiddle", "ffmiddle", CAP, [0.00805, 0.0125, 0.0], [0.0, 0.0, 0.0125], 3),
        ("C_ffdistal", "ffdistal", CAP, [0.00705, 0.012, 0.0], [0.0, 0.0, 0.012], 4),
        ("C_mfproximal", "mfproximal", CAP, [0.01, 0.0225, 0.0], [0.0, 0.0, 0.0225], 3),
        ("C_mfmiddle", "mfmiddle", CAP, [0.00805, 0.0125, 0.0], [0.0, 0.0, 0.0125], 3),
        ("C_mfdistal", "mfdistal", CAP, [0.00705, 0.012, 0.0], [0.0, 0.0, 0.012], 4),
        ("C_rfproximal", "rfproximal", CAP, [0.01, 0.0225, 0.0], [0.0, 0.0, 0.0225], 3),
        ("C_rfmiddle", "rfmiddle", CAP, [0.00805, 0.0125, 0.0], [0.0, 0.0, 0.0125], 3),
        ("C_rfdistal", "rfdistal", CAP, [0.00705, 0.012, 0.0], [0.0, 0.0, 0.012], 4),
        ("C_lfmetacarpal", "lfmetacarpal", BOX, [0.0095, 0.0111, 0.025], [-0.0165, 0.0, 0.01], 3),
        ("C_lfproximal", "lfproximal", CAP, [0.01, 0.0225, 0.0], [0.0, 0.0, 0.0225], 3),
        ("C_lfmiddle", "lfmiddle", CAP, [0.00805, 0.0125, 0.0], [0.0, 0.0, 0.0125], 3),
        ("C_lfdistal", "lfdistal", CAP, [0.00705, 0.012, 0.0], [0.0, 0.0, 0.012], 4),
        ("C_thproximal", "thproximal", CAP, [0.013, 0.019, 0.0], [0.0, 0.0, 0.019], 3),
        ("C_thmiddle", "thmiddle", CAP, [0.011, 0.016, 0.0], [0.0, 0.0, 0.016], 3),
        ("C_thdistal", "thdistal", CAP, [0.00918, 0.013, 0.0], [0.0, 0.0, 0.013], 4),
];

/// §3.10, as listed (C_lfdistal–C_rfdistal twice).
#[rustfmt::skip]
const PAIRS: [(&str, &str); 19] = [
    ("ffdistal", "thdistal"), ("ffmiddle", "thdistal"), ("ffproximal", "thdistal"), ("mfproximal", "thdistal"),
    ("mfdistal", "thdistal"), ("rfdistal", "thdistal"), ("lfdistal", "thdistal"), ("palm0", "thdistal"),
    ("mfdistal", "ffdistal"), ("rfdistal", "mfdistal"), ("lfdistal", "rfdistal"), ("mfproximal", "ffproximal"),
    ("rfproximal", "mfproximal"), ("lfproximal", "rfproximal"), ("lfdistal", "rfdistal"), ("lfdistal", "mfdistal"),
    ("lfdistal", "rfmiddle"), ("lfmiddle", "rfdistal"), ("lfmiddle", "rfmiddle"),
];

/// §3.13: world position and orientation at qpos0 after mj_forward.
const MOUNT_Q: [f64; 4] = [9.38184e-07, 9.38187e-07, -0.707108, 0.707105];
const THUMB_Q: [f64; 4] = [0.270469, -0.270467, -0.653336, 0.653334];
#[rustfmt::skip]
const POSES: [(&str, [f64; 3], [f64; 4]); 14] = [
    ("robot0:hand mount", [1.0, 1.25, 0.15], MOUNT_Q),
    ("robot0:forearm", [1.0, 1.25, 0.14], MOUNT_Q),
    ("robot0:wrist", [1.0, 0.994, 0.139999], MOUNT_Q),
    ("robot0:palm", [1.0, 0.96, 0.139999], MOUNT_Q),
    ("robot0:ffknuckle", [0.967, 0.865, 0.139999], MOUNT_Q),
    ("robot0:mfknuckle", [0.989, 0.861, 0.139999], MOUNT_Q),
    ("robot0:rfknuckle", [1.011, 0.865, 0.139999], MOUNT_Q),
    ("robot0:lfmetacarpal", [1.017, 0.916, 0.139999], MOUNT_Q),
    ("robot0:lfknuckle", [1.034, 0.872, 0.139999], MOUNT_Q),
    ("robot0:thbase", [0.966, 0.931, 0.148999], THUMB_Q),
    ("robot0:thhub", [0.939141, 0.904119, 0.148999], THUMB_Q),
    ("robot0:ffdistal", [0.967, 0.795, 0.139998], MOUNT_Q),
    ("robot0:thdistal", [0.916522, 0.881483, 0.148999], THUMB_Q),
    ("object", [1.0, 0.87, 0.2], ID_Q),
];

/// §3.11: fingertip site world positions at qpos0.
#[rustfmt::skip]
const TIP_SITES: [(&str, [f64; 3]); 5] = [
    ("ff", [0.967, 0.769, 0.139998]),
    ("mf", [0.989, 0.765, 0.139998]),
    ("rf", [1.011, 0.769, 0.139998]),
    ("lf", [1.034, 0.776, 0.139998]),
    ("th", [0.897085, 0.86203, 0.148999]),
];

/// §3.13: mass-matrix diagonal of the 24 hand dofs at qpos0 (armature included).
#[rustfmt::skip]
const M_DIAG: [f64; 24] = [
    0.015704, 0.010546, 0.0011573, 0.0011473, 0.0010375, 0.0010122, 0.0011586, 0.0011486, 0.0010377, 0.0010123,
    0.0011586, 0.0011486, 0.0010377, 0.0010123, 0.0012673, 0.0011586, 0.0011486, 0.0010377, 0.0010123, 0.00105,
    0.0012125, 0.001071, 0.001061, 0.0010141,
];

#[test]
fn counts_and_options() {
    let m = model();
    let f = m.ffi();
    assert_eq!((f.nq, f.nv, f.nu, f.na), (31, 30, 20, 0), "nq, nv, nu, na");
    // world + 26 hand bodies + cube + target (GR's floor0 marker body is dropped).
    assert_eq!((f.nbody, f.njnt, f.nmocap), (29, 25, 1), "nbody, njnt, nmocap");
    assert_eq!((f.ntendon, f.npair, f.neq, f.nmesh), (12, 19, 0, 0), "ntendon, npair, neq, nmesh");
    let o = m.opt();
    assert_eq!(o.timestep, 1.0 / 480.0, "timestep");
    assert_eq!((o.iterations, o.ls_iterations), (20, 50), "iterations, ls_iterations");
    assert_eq!(o.tolerance, 1e-8);
    assert_eq!(o.integrator, MjtIntegrator::mjINT_EULER as i32, "integrator");
    assert_eq!(o.cone, MjtCone::mjCONE_PYRAMIDAL as i32, "cone");
    assert_eq!(o.solver, MjtSolver::mjSOL_NEWTON as i32, "solver");
    assert_eq!(o.gravity, [0.0, 0.0, -9.81], "gravity");
}

#[test]
fn bodies_match_the_fact_table() {
    let m = model();
    for &(name, parent, mass, ipos, iquat, inertia) in BODIES {
        let b = id(&m, MjtObjBase::mjOBJ_BODY, &r(name));
        let want_parent = if parent == "world" { 0 } else { id(&m, MjtObjBase::mjOBJ_BODY, &r(parent)) };
        assert_eq!(m.body_parentid()[b] as usize, want_parent, "{name} parent");
        assert!((m.body_mass()[b] - mass).abs() < 1e-12, "{name} mass {}", m.body_mass()[b]);
        assert!(close(&m.body_ipos()[b], &ipos, 1e-12), "{name} COM {:?}", m.body_ipos()[b]);
        assert!(close(&m.body_iquat()[b], &normalized(iquat), 1e-9), "{name} inertial quat {:?}", m.body_iquat()[b]);
        assert!(close(&m.body_inertia()[b], &inertia, 1e-15), "{name} inertia {:?}", m.body_inertia()[b]);
    }
    let mount = id(&m, MjtObjBase::mjOBJ_BODY, "robot0:hand mount");
    let hand = m.body_subtreemass()[mount];
    assert!((hand - 5.011).abs() < 1e-9, "hand (mount subtree) mass {hand}");
    for (name, sub) in
        [("wrist", 0.911), ("palm", 0.611), ("ffknuckle", 0.044), ("lfmetacarpal", 0.119), ("thbase", 0.06)]
    {
        let s = m.body_subtreemass()[id(&m, MjtObjBase::mjOBJ_BODY, &r(name))];
        assert!((s - sub).abs() < 1e-9, "{name} subtree mass {s}");
    }

    // The cube: mass from density 567 over a 5 cm box, free joint right after the hand joints.
    let cube = id(&m, MjtObjBase::mjOBJ_BODY, "object");
    assert_eq!(m.body_parentid()[cube], 0);
    assert!((m.body_mass()[cube] - 0.070875).abs() < 1e-12, "cube mass {}", m.body_mass()[cube]);
    assert!(close(&m.body_inertia()[cube], &[2.953125e-05; 3], 1e-12), "cube inertia {:?}", m.body_inertia()[cube]);
    let g = id(&m, MjtObjBase::mjOBJ_GEOM, "object");
    assert_eq!(m.geom_bodyid()[g] as usize, cube);
    assert_eq!(m.geom_type()[g], MjtGeomBase::mjGEOM_BOX);
    assert_eq!(m.geom_size()[g], [0.025; 3], "cube half size");
    assert_eq!(m.geom_condim()[g], 4, "cube condim");
    assert_eq!((m.geom_contype()[g], m.geom_conaffinity()[g]), (1, 1), "cube collides");
    assert_eq!(m.geom_friction()[g], [1.0, 0.005, 0.0001], "cube friction");
    let j = id(&m, MjtObjBase::mjOBJ_JOINT, "object:joint");
    assert_eq!(j, 24);
    assert_eq!(m.jnt_type()[j], MjtJoint::mjJNT_FREE);
    assert_eq!((m.jnt_qposadr()[j], m.jnt_dofadr()[j]), (24, 24), "cube qpos/qvel address");
    assert_eq!(&m.dof_damping()[24..30], &[0.01; 6], "cube damping");
    assert_eq!(&m.qpos0()[24..31], &[1.0, 0.87, 0.2, 1.0, 0.0, 0.0, 0.0], "cube qpos0");
    assert_eq!(m.site_bodyid()[id(&m, MjtObjBase::mjOBJ_SITE, "object:center")] as usize, cube);

    // The goal marker: a mocap body whose box never collides.
    let t = id(&m, MjtObjBase::mjOBJ_BODY, "target");
    assert_eq!(m.body_parentid()[t], 0);
    assert_eq!(m.body_mocapid()[t], 0, "target is mocap 0");
    assert_eq!(m.body_pos()[t], [1.0, 0.87, 0.2], "target position");
    let g = id(&m, MjtObjBase::mjOBJ_GEOM, "target");
    assert_eq!(m.geom_bodyid()[g] as usize, t);
    assert_eq!(m.geom_size()[g], [0.025; 3], "target half size");
    assert_eq!((m.geom_contype()[g], m.geom_conaffinity()[g]), (0, 0), "target never collides");
    assert!(m.geom_rgba()[g][3] < 1.0, "target is semi-transparent");
    assert_eq!(m.site_bodyid()[id(&m, MjtObjBase::mjOBJ_SITE, "target:center")] as usize, t);
}

#[test]
fn joints_and_actuators_match_the_fact_table() {
    let m = model();
    for (k, &(name, body, axis, range)) in JOINTS.iter().enumerate() {
        let j = id(&m, MjtObjBase::mjOBJ_JOINT, &r(name));
        assert_eq!(j, k, "{name} order");
        assert_eq!((m.jnt_qposadr()[j] as usize, m.jnt_dofadr()[j] as usize), (k, k), "{name} address");
        assert_eq!(m.jnt_type()[j], MjtJoint::mjJNT_HINGE, "{name} type");
        assert_eq!(m.jnt_bodyid()[j] as usize, id(&m, MjtObjBase::mjOBJ_BODY, &r(body)), "{name} body");
        assert!(close(&m.jnt_axis()[j], &axis, 1e-6), "{name} axis {:?}", m.jnt_axis()[j]);
        assert!(m.jnt_limited()[j], "{name} limited");
        assert_eq!(m.jnt_range()[j], range, "{name} range");
        assert_eq!(m.jnt_margin()[j], 0.01, "{name} limit margin");
        let wrist = name.starts_with("WR");
        let (damping, armature) = if wrist { (0.5, 0.005) } else { (0.1, 0.001) };
        assert_eq!(m.dof_damping()[k], damping, "{name} damping");
        assert_eq!(m.dof_armature()[k], armature, "{name} armature");
        assert_eq!(m.dof_frictionloss()[k], 0.001, "{name} frictionloss");
        assert_eq!(m.qpos0()[k], 0.0, "{name} qpos0");
    }
    for (a, &(joint, kp, force, ctrlrange)) in ACTUATORS.iter().enumerate() {
        let name = r(&format!("A_{joint}"));
        assert_eq!(id(&m, MjtObjBase::mjOBJ_ACTUATOR, &name), a, "{name} order");
        assert_eq!(m.actuator_trntype()[a], MjtTrn::mjTRN_JOINT, "{name} drives a joint");
        let j = id(&m, MjtObjBase::mjOBJ_JOINT, &r(joint));
        assert_eq!(m.actuator_trnid()[a][0] as usize, j, "{name} joint");
        assert_eq!(m.actuator_gear()[a][0], 1.0, "{name} gear");
        assert_eq!(m.actuator_dyntype()[a], MjtDyn::mjDYN_NONE, "{name} no activation");
        assert_eq!(m.actuator_gainprm()[a][0], kp, "{name} kp");
        assert_eq!(m.actuator_biastype()[a], MjtBias::mjBIAS_AFFINE, "{name} bias type");
        assert_eq!(&m.actuator_biasprm()[a][..3], &[0.0, -kp, 0.0], "{name} bias = -kp·q, kv 0");
        assert!(m.actuator_ctrllimited()[a] && m.actuator_forcelimited()[a], "{name} limited");
        assert_eq!(m.actuator_forcerange()[a], [-force, force], "{name} forcerange");
        assert_eq!(m.actuator_ctrlrange()[a], ctrlrange, "{name} ctrlrange");
        assert_eq!(m.actuator_ctrlrange()[a], m.jnt_range()[j], "{name} ctrlrange = joint range");
    }
    // The distal J0 joints are driven by no actuator.
    for f in FINGERS {
        let j = id(&m, MjtObjBase::mjOBJ_JOINT, &r(&format!("{f}J0")));
        assert!((0..20).all(|a| m.actuator_trnid()[a][0] as usize != j), "{f}J0 is actuated");
    }
}

#[test]
fn coupling_tendons_match_the_fact_table() {
    let m = model();
    let wrap = |w: usize| (m.wrap_type()[w], m.wrap_objid()[w] as usize, m.wrap_prm()[w]);
    for f in FINGERS {
        let [j0, j1] = [0, 1].map(|k| id(&m, MjtObjBase::mjOBJ_JOINT, &r(&format!("{f}J{k}"))));
        for (suffix, c0, c1, range) in TENDONS {
            let name = r(&format!("T_{f}J1{suffix}"));
            let t = id(&m, MjtObjBase::mjOBJ_TENDON, &name);
            assert!(m.tendon_limited()[t], "{name} limited");
            assert_eq!(m.tendon_range()[t], range, "{name} range");
            assert_eq!(m.tendon_num()[t], 2, "{name} is a two-joint tendon");
            let adr = m.tendon_adr()[t] as usize;
            assert_eq!(wrap(adr), (MjtWrap::mjWRAP_JOINT, j0, c0), "{name} first term");
            assert_eq!(wrap(adr + 1), (MjtWrap::mjWRAP_JOINT, j1, c1), "{name} second term");
        }
    }
}

#[test]
fn geoms_pairs_sites_and_sensors_match_the_fact_table() {
    let m = model();
    for &(name, body, kind, size, pos, condim) in GEOMS {
        let g = id(&m, MjtObjBase::mjOBJ_GEOM, &r(name));
        assert_eq!(m.geom_bodyid()[g] as usize, id(&m, MjtObjBase::mjOBJ_BODY, &r(body)), "{name} body");
        assert_eq!(m.geom_type()[g], kind, "{name} type");
        assert!(close(&m.geom_size()[g], &size, 1e-12), "{name} size {:?}", m.geom_size()[g]);
        assert!(close(&m.geom_pos()[g], &pos, 1e-12), "{name} pos {:?}", m.geom_pos()[g]);
        assert_eq!(m.geom_condim()[g], condim, "{name} condim");
        // Hand geoms touch the cube but not each other (only the explicit pairs).
        assert_eq!((m.geom_contype()[g], m.geom_conaffinity()[g]), (1, 0), "{name} contype/conaffinity");
        assert_eq!(m.geom_friction()[g], [1.0, 0.005, 0.0001], "{name} friction");
        assert_eq!(m.geom_margin()[g], 0.0, "{name} margin");
        assert!(m.geom_rgba()[g][3] > 0.0 && m.geom_group()[g] <= 2, "{name} is visible by default");
    }
    // C_wrist lies along the body y axis.
    let w = id(&m, MjtObjBase::mjOBJ_GEOM, "robot0:C_wrist");
    assert!(close(&m.geom_quat()[w], &normalized([0.707, 0.707, 0.0, 0.0]), 1e-9), "C_wrist quat");
    // The two 1 mm boxes at the thumb joints keep asset_class's geom defaults.
    for name in ["V_thbase", "V_thhub"] {
        let g = id(&m, MjtObjBase::mjOBJ_GEOM, &r(name));
        assert_eq!(m.geom_size()[g], [0.001; 3], "{name} size");
        assert_eq!((m.geom_contype()[g], m.geom_conaffinity()[g]), (1, 1), "{name} contype/conaffinity");
        assert_eq!((m.geom_friction()[g], m.geom_margin()[g]), ([1.0, 0.005, 0.001], 0.0005), "{name}");
    }

    let mut want: Vec<(usize, usize)> = PAIRS
        .iter()
        .map(|(a, b)| {
            let (a, b) = (
                id(&m, MjtObjBase::mjOBJ_GEOM, &r(&format!("C_{a}"))),
                id(&m, MjtObjBase::mjOBJ_GEOM, &r(&format!("C_{b}"))),
            );
            (a.min(b), a.max(b))
        })
        .collect();
    let mut got: Vec<(usize, usize)> = (0..m.ffi().npair as usize)
        .map(|p| {
            let (a, b) = (m.pair_geom1()[p] as usize, m.pair_geom2()[p] as usize);
            assert_eq!(m.pair_dim()[p], 1, "pair {p} is frictionless");
            (a.min(b), a.max(b))
        })
        .collect();
    want.sort();
    got.sort();
    assert_eq!(got, want, "contact pairs");

    // Sensors: the 10 fingertip force/torque sensors first, 3 values each, at the S_*tip sites.
    for (k, tip) in TIPS.iter().enumerate() {
        let site = id(&m, MjtObjBase::mjOBJ_SITE, &r(&format!("S_{tip}tip")));
        let distal = id(&m, MjtObjBase::mjOBJ_BODY, &r(&format!("{tip}distal")));
        assert_eq!(m.site_bodyid()[site] as usize, distal, "S_{tip}tip body");
        for (i, (what, kind)) in
            [("force", MjtSensor::mjSENS_FORCE), ("torque", MjtSensor::mjSENS_TORQUE)].iter().enumerate()
        {
            let name = r(&format!("{tip}_{what}"));
            let s = id(&m, MjtObjBase::mjOBJ_SENSOR, &name);
            assert_eq!(s, 2 * k + i, "{name} order");
            assert_eq!(m.sensor_type()[s], *kind, "{name} type");
            assert_eq!(
                (m.sensor_objtype()[s], m.sensor_objid()[s] as usize),
                (MjtObjBase::mjOBJ_SITE, site),
                "{name} site"
            );
            assert_eq!((m.sensor_adr()[s], m.sensor_dim()[s]), (6 * k as i32 + 3 * i as i32, 3), "{name} address");
        }
    }
}

#[test]
fn qpos0_poses_and_mass_matrix_match_the_fact_table() {
    let m = model();
    let mut d = MjData::new(m.clone());
    d.forward();
    for (name, pos, quat) in POSES {
        let b = id(&m, MjtObjBase::mjOBJ_BODY, name);
        assert!(close(&d.xpos()[b], &pos, 1e-5), "{name} world pos {:?} vs {pos:?}", d.xpos()[b]);
        assert!(close(&d.xquat()[b], &quat, 1e-5), "{name} world quat {:?} vs {quat:?}", d.xquat()[b]);
    }
    for (tip, pos) in TIP_SITES {
        let s = id(&m, MjtObjBase::mjOBJ_SITE, &r(&format!("S_{tip}tip")));
        assert!(close(&d.site_xpos()[s], &pos, 1e-5), "S_{tip}tip world pos {:?} vs {pos:?}", d.site_xpos()[s]);
    }
    let nv = m.ffi().nv as usize;
    let mut full = vec![0.0; nv * nv];
    d.full_m(&mut full).unwrap();
    let mut worst = 0.0f64;
    for (k, want) in M_DIAG.iter().enumerate() {
        let got = full[k * nv + k];
        worst = worst.max((got - want).abs() / want);
        // The table prints 5 significant digits (%g): allow half a unit in the 5th, no more
        // (0.00101225 appears there both as 0.0010122 and as 0.0010123).
        let half_unit = 0.5 * 10f64.powf(want.log10().floor() - 4.0);
        assert!((got - want).abs() <= half_unit * (1.0 + 1e-6), "M[{k},{k}] ({}) {got} vs {want}", JOINTS[k].0);
    }
    println!("mass-matrix diagonal: worst relative deviation from §3.13 {worst:.1e}");
}

/// Step from qpos0 with ctrl at the ctrlrange centres (GR's zero action).
fn settle(d: &mut MjData<Arc<MjModel>>, seconds: f64) {
    let m = d.model().clone();
    for a in 0..20 {
        let [lo, hi] = m.actuator_ctrlrange()[a];
        d.ctrl_mut()[a] = 0.5 * (lo + hi);
    }
    let n = (seconds / m.opt().timestep).round() as usize;
    for _ in 0..n {
        d.step();
    }
}

/// §3.14 at 2 s (GR's model, dt 0.002, plain mj_step from qpos0 at the ctrlrange centres).
const REST_POS: [f64; 3] = [1.0098, 0.87877, 0.16608];
#[rustfmt::skip]
const REST_JOINTS: [(&str, f64); 8] = [
    ("WRJ1", -0.1745), ("WRJ0", -0.1924), ("FFJ2", 0.7706), ("FFJ1", 0.7841),
    ("FFJ0", 0.7535), ("LFJ4", 0.3761), ("THJ3", 0.5886), ("THJ0", -0.7862),
];

/// §3.14: the cube drops ≈2.4 cm onto the palm and rests there; the coupling tendons hold each
/// distal joint on its J1 (T_FFJ1c at its −1 mm limit).
#[test]
fn the_cube_rests_in_the_upturned_palm_for_2_s() {
    let m = model();
    let mut d = MjData::new(m.clone());
    let mut min_z = f64::INFINITY;
    for _ in 0..20 {
        settle(&mut d, 0.1);
        min_z = min_z.min(d.qpos()[26]);
    }
    let cube = &d.qpos()[24..27];
    println!("cube after 2 s: pos {cube:?} quat {:?}, ncon {}, min z {min_z:.4}", &d.qpos()[27..31], d.ncon());
    let name = |g: i32| m.id_to_name(MjtObjBase::mjOBJ_GEOM, g as usize).unwrap_or("?").to_string();
    for c in d.contact() {
        println!("  contact {} – {} (dim {}, dist {:.2e})", name(c.geom1), name(c.geom2), c.dim, c.dist);
    }
    assert!(d.warning().iter().all(|w| w.number == 0), "MuJoCo warnings while settling");
    assert!(min_z > 0.04, "cube fell off the palm (min z {min_z})");
    // Ours differs from GR's there in dt (1/480 vs 0.002) and in the forearm box, which the cube
    // never touches; measured, that moves the rest point by < 0.2 mm. 2 mm per axis (a twelfth of
    // the cube's half size) is far above that and far below what a cube that slid across the palm,
    // tipped over or was pushed by a wrong finger would show (centimetres).
    assert!(close(cube, &REST_POS, 0.002), "cube at {cube:?}, §3.14 has {REST_POS:?}");
    let j = |name: &str| d.qpos()[id(&m, MjtObjBase::mjOBJ_JOINT, &r(name))];
    for (name, want) in REST_JOINTS {
        // §3.14 prints 4 decimals; 0.005 rad leaves room for the dt difference (measured ≤ 0.0004).
        assert!((j(name) - want).abs() < 0.005, "{name} settled at {:.4}, §3.14 has {want}", j(name));
    }

    // Coupling: −1 mm ≤ 0.00705·J0 − 0.00805·J1 ≤ 1 mm, with 0.1 mm for the soft limit.
    for f in FINGERS {
        let (q0, q1) = (j(&format!("{f}J0")), j(&format!("{f}J1")));
        let len = 0.00705 * q0 - 0.00805 * q1;
        println!("{f}: J1 {q1:.4} J0 {q0:.4} coupling length {len:.7}");
        assert!(len.abs() <= 0.001 + 1e-4, "{f}J0 {q0} does not follow {f}J1 {q1} (length {len})");
        assert!(q1 > 0.5, "{f}J1 {q1} did not flex towards its 0.7855 target");
    }
}

/// The fingertip force sensors measure what holds the distal link up: once the hand has settled,
/// a distal link nothing touches carries exactly its own weight; one something presses on carries
/// more (at rest that is RF's, pressed by LF's middle link through the C_lfmiddle–C_rfdistal pair).
#[test]
fn fingertip_force_sensors_read_the_distal_links_load() {
    let m = model();
    let mut d = MjData::new(m.clone());
    settle(&mut d, 2.0);
    let (mut free, mut loaded) = (0, 0);
    for (k, tip) in TIPS.iter().enumerate() {
        let force = &d.sensordata()[6 * k..6 * k + 3];
        let norm = force.iter().map(|x| x * x).sum::<f64>().sqrt();
        let distal = id(&m, MjtObjBase::mjOBJ_BODY, &r(&format!("{tip}distal")));
        let weight = m.body_mass()[distal] * 9.81;
        let body = |g: i32| m.geom_bodyid()[g as usize] as usize;
        let touched = d.contact().iter().any(|c| body(c.geom1) == distal || body(c.geom2) == distal);
        println!("{tip}: |force| {norm:.5} N, weight {weight:.5} N, touched {touched}");
        if touched {
            loaded += 1;
            assert!(norm > 1.1 * weight, "{tip}: it is touched, yet |force| {norm} ≈ weight {weight}");
        } else {
            free += 1;
            assert!((norm - weight).abs() < 0.01 * weight, "{tip}: |force| {norm} vs its weight {weight}");
        }
    }
    assert!(free > 0 && loaded > 0, "want both cases: {free} free, {loaded} touched tips");
}

#[test]
fn the_goal_marker_never_collides() {
    let m = model();
    let mut d = MjData::new(m.clone());
    let target = id(&m, MjtObjBase::mjOBJ_GEOM, "target");
    let cube = id(&m, MjtObjBase::mjOBJ_GEOM, "object");
    let mut cube_contacts = 0;
    for _ in 0..200 {
        // Keep the marker inside the cube (and through the palm once the cube lands).
        let p: [f64; 3] = d.qpos()[24..27].try_into().unwrap();
        d.mocap_pos_mut()[0] = p;
        d.step();
        for c in d.contact() {
            assert!(c.geom1 as usize != target && c.geom2 as usize != target, "contact with the target");
            cube_contacts += usize::from(c.geom1 as usize == cube || c.geom2 as usize == cube);
        }
    }
    assert!(d.xpos()[id(&m, MjtObjBase::mjOBJ_BODY, "target")][2] < 0.2, "the mocap marker follows mocap_pos");
    assert!(cube_contacts > 0, "the cube never landed, so the check saw no contacts");
}

/// Raw physics speed with noisy controls (not asserted; `--nocapture` shows it). Compare with
/// docs/tasks.md §5.2: 15.3 k mj_step/s for GR's mesh-stripped model (dt 0.002, nv 36).
#[test]
fn raw_step_speed() {
    let m = model();
    let mut d = MjData::new(m.clone());
    let mut seed = 0x2545_f491_4f6c_dd1du64;
    let mut noise = || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    let n = 20_000;
    let start = std::time::Instant::now();
    for _ in 0..n {
        for a in 0..20 {
            let [lo, hi] = m.actuator_ctrlrange()[a];
            d.ctrl_mut()[a] = 0.5 * (lo + hi) + 0.2 * (hi - lo) * noise();
        }
        d.step();
    }
    let s = start.elapsed().as_secs_f64();
    println!(
        "hand: {n} mj_step in {s:.3} s = {:.1} k mj_step/s ({:.1} µs/step), ncon at the end {}",
        n as f64 / s / 1e3,
        s / n as f64 * 1e6,
        d.ncon()
    );
}
