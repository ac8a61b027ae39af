//! The handstand task: reward terms on hand-built states (the hind-leg stance itself scores
//! full orientation and height), the contact cost on the lifted feet, the stand metric, the
//! saved state, and configuration errors.

use tasks::handstand::{self, Handstand, TERMS};
use tasks::{Task, TaskParams};

fn task(pairs: &str) -> Handstand {
    let mut p = TaskParams::named("handstand");
    p.options = pairs.parse().unwrap();
    Handstand::from_params(&p).unwrap()
}

fn term(raw: &[f64], name: &str) -> f64 {
    raw[TERMS.iter().position(|t| *t == name).unwrap()]
}

#[test]
fn reward_kernels_match_hand_values() {
    let up = [0.0, 0.0, 1.0];
    assert_eq!(handstand::orientation(up, up), 1.0);
    assert_eq!(handstand::orientation([0.0, 0.0, -1.0], up), 0.0);
    assert!((handstand::orientation([1.0, 0.0, 0.0], up) - 0.25).abs() < 1e-12);
    assert_eq!(handstand::height(0.6, 0.53, 0.1), 1.0);
    assert!((handstand::height(0.43, 0.53, 0.1) - (-1.0f64).exp()).abs() < 1e-12);
    assert!((handstand::height(0.43, 0.53, 1.0) - (-0.1f64).exp()).abs() < 1e-12);
    assert!((handstand::squared_distance(&[1.0, 2.0], &[0.5, 2.0]) - 0.25).abs() < 1e-12);
}

#[test]
fn the_hind_leg_stance_scores_full_orientation_and_height() {
    let mut t = task("domain_randomization = false");
    let mut obs = vec![0f32; handstand::OBS_DIM];
    t.reset(Some(0), &mut obs);
    let qpos = t.upright_qpos(0.3);
    t.place(qpos);
    let go1 = t.quadruped();
    let axis = go1.trunk_axis(0);
    assert!(axis[2] > 1.0 - 1e-9, "body x should point up: {axis:?}");
    // The rear hips stand 0.188 m below the trunk origin, the legs reach ~0.27 m below them.
    let z = go1.imu_height();
    assert!((0.45..0.52).contains(&z), "upright IMU height {z}");
    assert!(t.standing(), "the stance meets the stand metric");
    let raw = t.raw_terms(false, false);
    assert!((term(&raw, "orientation") - 1.0).abs() < 1e-9);
    assert!((term(&raw, "height") - (-(0.53 - z) / 0.1).exp()).abs() < 1e-12);
    assert!((term(&raw, "stand") - term(&raw, "orientation") * term(&raw, "height")).abs() < 1e-12);
    assert_eq!(term(&raw, "lifted_feet_contact"), 0.0, "the front feet are in the air");
    assert_eq!(term(&raw, "pose"), 0.0, "front legs at home");
    assert_eq!(term(&raw, "limb_contact"), 0.0, "only the rear feet touch");
    assert_eq!(term(&raw, "termination"), 0.0);
}

#[test]
fn on_all_fours_the_front_feet_pay_and_orientation_is_a_quarter() {
    let mut t =
        task("domain_randomization = false\nupright_start = 0.0\nreset_joint_noise = 0.0\naction_centre = \"home\"");
    let mut obs = vec![0f32; handstand::OBS_DIM];
    t.reset(Some(1), &mut obs);
    for _ in 0..50 {
        t.step(&[0.0; 12], &mut obs);
    }
    let raw = t.raw_terms(false, false);
    assert_eq!(term(&raw, "lifted_feet_contact"), 2.0);
    assert_eq!(term(&raw, "limb_contact"), 0.0, "standing on its feet");
    assert!((term(&raw, "orientation") - 0.25).abs() < 0.05, "near-level body: {}", term(&raw, "orientation"));
    assert!(term(&raw, "stand") < 0.25 * 0.15, "all fours pay little of the stand: {}", term(&raw, "stand"));
    assert!(!t.standing());
    let m = t.episode_metrics();
    assert_eq!(m.iter().find(|(k, _)| *k == "success").unwrap().1, 0.0);
}

/// The return of a zero action over 2 s (or until the episode ends) from the hind-leg stance.
fn zero_action_return(centre: &str) -> f64 {
    let mut t = task(&format!(
        "domain_randomization = false\nupright_start = 1.0\nreset_joint_noise = 0.0\naction_centre = \"{centre}\"\n\
         stance_lost_deg = 0.0\nreward_scales = {{ termination = 0.0 }}"
    ));
    let mut obs = vec![0f32; handstand::OBS_DIM];
    t.reset(Some(2), &mut obs);
    let mut total = 0.0;
    for _ in 0..100 {
        let r = t.step(&[0.0; 12], &mut obs);
        total += r.reward;
        if r.terminated {
            break;
        }
    }
    total
}

#[test]
fn the_stance_centre_makes_a_zero_action_hold_the_stance() {
    let (stance, home) = (zero_action_return("stance"), zero_action_return("home"));
    // Centred on home, the rear hips swing back under the trunk and it falls on its limbs
    // (every step's reward clipped to 0); centred on the stance, the unbalanced pose stands
    // for most of a second before it tips.
    assert!(stance > 0.3 && stance > 4.0 * home, "stance {stance}, home {home}");
}

#[test]
fn a_zero_action_on_the_stance_centre_stands_for_over_a_second() {
    // STANCE_OFFSETS is the best constant action of a grid search: ~1.8 s mean nominal.
    let mut t = task("domain_randomization = false\nupright_start = 1.0\nreset_joint_noise = 0.0");
    let mut obs = vec![0f32; handstand::OBS_DIM];
    let holds: Vec<f64> = (0..4)
        .map(|seed| {
            t.reset(Some(seed), &mut obs);
            for _ in 0..250 {
                if t.step(&[0.0; 12], &mut obs).terminated {
                    break;
                }
            }
            t.episode_metrics().iter().find(|(k, _)| *k == "longest_stand_s").unwrap().1
        })
        .collect();
    let mean = holds.iter().sum::<f64>() / holds.len() as f64;
    assert!(mean >= 1.0, "longest stands {holds:?}");
}

#[test]
fn tipping_out_of_the_stance_ends_the_episode_with_the_fall_cost() {
    // Started on the hind legs, a zero action stands for a while, then the body tips past 45° and
    // the episode ends on that step, paying termination × dt; without the rule it runs on.
    let steps_until_done = |lost: f64| {
        let mut t = task(&format!(
            "domain_randomization = false\nupright_start = 1.0\nreset_joint_noise = 0.0\nstance_lost_deg = {lost}"
        ));
        let mut obs = vec![0f32; handstand::OBS_DIM];
        t.reset(Some(4), &mut obs);
        let end = (0..250).map(|_| t.step(&[0.0; 12], &mut obs)).position(|r| r.terminated);
        (end, t)
    };
    let (end, t) = steps_until_done(45.0);
    let end = end.expect("it tips");
    let axis = t.quadruped().trunk_axis(0)[2];
    assert!(axis < 45f64.to_radians().cos(), "axis z {axis} at step {end}");
    let paid = t.reward_terms().iter().find(|(k, _)| *k == "termination").unwrap().1;
    assert!((paid - (-100.0 * 0.02)).abs() < 1e-12, "{paid}");
    let (without, _) = steps_until_done(0.0);
    assert!(without.is_none_or(|w| w > end), "without the rule: {without:?}, with it: {end}");
}

#[test]
fn resets_follow_upright_start() {
    let count_upright = |p: f64| {
        let mut t = task(&format!("domain_randomization = false\nupright_start = {p}"));
        let mut obs = vec![0f32; handstand::OBS_DIM];
        (0..40)
            .filter(|s| {
                t.reset(Some(*s), &mut obs);
                t.quadruped().trunk_axis(0)[2] > 0.9
            })
            .count()
    };
    assert_eq!(count_upright(0.0), 0);
    assert_eq!(count_upright(1.0), 40);
    let half = count_upright(0.5);
    assert!((10..=30).contains(&half), "{half} of 40 upright at p = 0.5");
}

#[test]
fn saved_state_resumes_bitwise_mid_episode() {
    let run = |t: &mut Handstand, steps: usize, obs: &mut Vec<f32>| -> Vec<(Vec<f32>, f64)> {
        (0..steps)
            .map(|k| {
                let a: Vec<f32> = (0..12).map(|j| ((k * 5 + j) as f32 * 0.29).sin() * 0.4).collect();
                let r = t.step(&a, obs);
                if r.done() {
                    t.reset(None, obs);
                }
                (obs.clone(), r.reward)
            })
            .collect()
    };
    let mut a = task("target_cone_deg = 10.0");
    let mut obs = vec![0f32; handstand::OBS_DIM];
    a.reset(Some(4), &mut obs);
    run(&mut a, 23, &mut obs);
    let saved = a.save_state();
    let mut obs_b = obs.clone();
    let tail_a = run(&mut a, 60, &mut obs);
    let mut b = task("target_cone_deg = 10.0");
    b.reset(Some(77), &mut [0f32; handstand::OBS_DIM]);
    b.load_state(&saved).unwrap();
    let tail_b = run(&mut b, 60, &mut obs_b);
    assert_eq!(tail_a, tail_b);
    assert_eq!(a.episode_metrics(), b.episode_metrics());
}

#[test]
fn bad_options_are_clear_errors() {
    // (option, what the error must name)
    let cases: [(&str, &[&str]); 5] = [
        ("uprite_start = 0.5", &["uprite_start"]),
        ("upright_start = 1.5", &["task.upright_start"]),
        ("height_sigma = 0.0", &["task.height_sigma"]),
        ("stance_lost_deg = -5.0", &["task.stance_lost_deg"]),
        ("action_centre = \"sky\"", &["action_centre", "stance"]),
    ];
    for (option, names) in cases {
        let mut p = TaskParams::named("handstand");
        p.options = option.parse().unwrap();
        let err = Handstand::from_params(&p).err().unwrap().to_string();
        assert!(names.iter().all(|n| err.contains(n)), "{option}: {err}");
    }
}

#[test]
fn limbs_on_the_floor_are_counted() {
    let mut t = task("domain_randomization = false\nupright_start = 0.0\nreset_joint_noise = 0.0");
    let mut obs = vec![0f32; handstand::OBS_DIM];
    t.reset(Some(2), &mut obs);
    // The trunk lowered to 8 cm: the folded legs' thighs and calves lie in the floor.
    let mut qpos = t.physics().unwrap().qpos().to_vec();
    qpos[2] = 0.08;
    t.set_state(&qpos, &[0.0; 18]);
    let raw = t.raw_terms(false, false);
    assert!(term(&raw, "limb_contact") >= 4.0, "{}", term(&raw, "limb_contact"));
}
