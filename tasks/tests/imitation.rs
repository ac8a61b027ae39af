//! The imitation task: the retargeted clip (joint limits, still stance feet), the reward kernels
//! on hand-built states, the clip's checksum, the saved state and configuration errors. The clip
//! is the set-up's copy (vendor/motions/dog_pace.txt; `./wb test` runs the set-up first).

use tasks::imitation::{self, Feet, Imitation, TERMS};
use tasks::{Task, TaskParams};

fn params(pairs: &str) -> TaskParams {
    let mut p = TaskParams::named("imitation");
    p.options = pairs.parse().unwrap();
    p
}

fn task(pairs: &str) -> Imitation {
    Imitation::from_params(&params(pairs)).unwrap()
}

#[test]
fn the_retargeted_clip_stays_within_go1_joint_limits() {
    let t = task("");
    let m = t.robot().sim.model();
    let trn = m.actuator_trnid();
    let motion = t.motion();
    assert_eq!(motion.frames.len(), 39);
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for f in &motion.frames {
        for j in 0..12 {
            let [rlo, rhi] = m.jnt_range()[trn[j][0] as usize];
            let q = f.joints[j];
            assert!(q.is_finite() && q > rlo && q < rhi, "joint {j} at {q} outside [{rlo}, {rhi}]");
            lo[j % 3] = lo[j % 3].min(q);
            hi[j % 3] = hi[j % 3].max(q);
        }
    }
    let z: Vec<f64> = motion.frames.iter().map(|f| f.pos[2]).collect();
    let (zlo, zhi) = (z.iter().cloned().fold(f64::INFINITY, f64::min), z.iter().cloned().fold(0.0, f64::max));
    let speed = motion.cycle_delta[0] / motion.duration();
    println!(
        "abduction {:.3}..{:.3}, hip {:.3}..{:.3}, knee {:.3}..{:.3} rad",
        lo[0], hi[0], lo[1], hi[1], lo[2], hi[2]
    );
    println!("trunk z {zlo:.3}..{zhi:.3} m, speed {speed:.3} m/s, cycle {:.3} s", motion.duration());
    // The pace the clip shows (docs/tasks.md §2.5): ~0.9 m/s forward at a trunk height of ~0.36 m.
    assert!((0.8..1.0).contains(&speed), "speed {speed}");
    assert!(zlo > 0.33 && zhi < 0.39, "trunk z {zlo}..{zhi}");
}

#[test]
fn stance_feet_stay_still_in_the_world() {
    let mut t = task("");
    let motion = t.motion().clone();
    let n = motion.frames.len() - 1;
    // Two cycles, so that stances across the clip's wrap are whole.
    let feet: Vec<[[f64; 3]; 4]> = (0..2 * n)
        .map(|i| {
            let (f, _) = motion.at(i as f64 * motion.frame_dt);
            t.feet_of(&f)
        })
        .collect();
    let mut worst: f64 = 0.0;
    for l in 0..4 {
        let z_min = feet.iter().map(|f| f[l][2]).fold(f64::INFINITY, f64::min);
        // The foot sphere (r 0.023) on the ground: its centre within 5 mm of its lowest.
        assert!((0.015..0.03).contains(&z_min), "leg {l}: lowest foot centre {z_min}");
        let stance: Vec<bool> = feet.iter().map(|f| f[l][2] < z_min + 0.005).collect();
        let mut i = 0;
        while i < stance.len() {
            if !stance[i] {
                i += 1;
                continue;
            }
            let start = i;
            while i < stance.len() && stance[i] {
                i += 1;
            }
            // Only stances seen whole (not cut by the window's ends).
            if start > 0 && i < stance.len() {
                let drift = (start..i)
                    .map(|k| (feet[k][l][0] - feet[start][l][0]).hypot(feet[k][l][1] - feet[start][l][1]))
                    .fold(0.0, f64::max);
                println!("leg {l}: stance frames {start}..{i}, drift {drift:.4} m");
                worst = worst.max(drift);
                assert!(i - start >= 3, "leg {l}: a stance of {} frames", i - start);
            }
        }
    }
    assert!(worst > 0.0, "no whole stance found");
    assert!(worst < 0.03, "stance feet slide {worst} m");
}

#[test]
fn the_kernels_give_hand_values() {
    // Σ (0.1² + 0.2²) = 0.05 → exp(−5 · 0.05)
    assert!((imitation::pose_reward(&[0.1, 0.2], &[0.0, 0.0], 5.0) - (-0.25f64).exp()).abs() < 1e-12);
    assert!((imitation::velocity_reward(&[1.0, 2.0], &[0.0, 0.0], 0.1) - (-0.5f64).exp()).abs() < 1e-12);
    // Root 10 cm off and turned 0.2 rad about z: exp(−20 (0.01 + 0.5·0.04)).
    let q = [0.1f64.cos(), 0.0, 0.0, 0.1f64.sin()];
    let r = imitation::root_pose_reward([0.1, 0.0, 0.3], q, [0.0, 0.0, 0.3], [1.0, 0.0, 0.0, 0.0], 20.0);
    assert!((r - (-20.0f64 * 0.03).exp()).abs() < 1e-12, "{r}");
    // ‖Δv‖² = 0.25, ‖Δω‖² = 1 → exp(−2 (0.25 + 0.1))
    let r = imitation::root_velocity_reward([0.5, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0; 3], [0.0; 3], 2.0);
    assert!((r - (-0.7f64).exp()).abs() < 1e-12);
    // End effectors: the same feet around a root turned by 90° are the same in the heading
    // frame, so only the height difference (one foot 1 cm lower) counts, ×3.
    let a = Feet {
        root: [0.0; 3],
        heading: 0.0,
        feet: [[0.2, -0.1, 0.02], [0.2, 0.1, 0.02], [-0.2, -0.1, 0.02], [-0.2, 0.1, 0.02]],
    };
    let turn = |p: [f64; 3]| [1.0 - p[1], 2.0 + p[0], p[2]];
    let mut b = Feet { root: turn([0.0; 3]), heading: std::f64::consts::FRAC_PI_2, feet: a.feet.map(turn) };
    assert!((imitation::end_effector_reward(&a, &b, 40.0, 3.0) - 1.0).abs() < 1e-12);
    b.feet[0][2] -= 0.01;
    let r = imitation::end_effector_reward(&a, &b, 40.0, 3.0);
    assert!((r - (-40.0f64 * 3.0 * 1e-4).exp()).abs() < 1e-12, "{r}");
    // And a horizontal slip of 2 cm in the heading frame.
    b.feet[0][2] += 0.01;
    b.feet[0][1] += 0.02;
    let r = imitation::end_effector_reward(&a, &b, 40.0, 3.0);
    assert!((r - (-40.0f64 * 4e-4).exp()).abs() < 1e-12, "{r}");
}

#[test]
fn on_the_reference_every_term_is_one_and_off_it_less() {
    let mut t = task("domain_randomization = false\nref_state_init_prob = 1.0");
    let mut obs = vec![0f32; imitation::OBS_DIM];
    t.reset(Some(3), &mut obs);
    let r = *t.reference();
    let (qpos, qvel) = t.qpos_qvel(&r.frame, &r.vel);
    t.set_state(&qpos, &qvel);
    let k = t.kernels();
    for (name, v) in TERMS.iter().zip(k) {
        assert!((v - 1.0).abs() < 1e-9, "{name} = {v} on the reference pose");
    }
    // Knees bent 0.1 rad further: only the pose and end-effector terms drop, the pose one to
    // exp(−5 · 4 · 0.01).
    let mut bent = qpos.clone();
    for leg in 0..4 {
        bent[t.robot().qpos_adr[3 * leg + 2]] -= 0.1;
    }
    t.set_state(&bent, &qvel);
    let k = t.kernels();
    assert!((k[0] - (-0.2f64).exp()).abs() < 1e-9, "pose {}", k[0]);
    assert!(k[2] < 0.99, "end effector {}", k[2]);
    assert!((k[1] - 1.0).abs() < 1e-9 && (k[3] - 1.0).abs() < 1e-9 && (k[4] - 1.0).abs() < 1e-9, "{k:?}");
    // The weights sum to one, so the reward of a perfect step is 1.
    let w = t.config().reward_weights.table();
    assert!((w.iter().sum::<f64>() - 1.0).abs() < 1e-12);
}

#[test]
fn a_rollout_logs_every_term_and_ends_on_drift() {
    // Standing still (Peng's pose-offset action at zero) while the reference walks on at
    // 0.9 m/s: without the cycle re-sync the
    // root drift passes 1 m after about 1.1 s; with it the reference restarts on the robot at
    // each cycle, so the drift stays near one cycle's stride (0.58 m) and the episode runs out.
    for (sync, max_steps) in [(false, 80), (true, 1000)] {
        let mut t = task(&format!("cycle_sync = {sync}\naction = \"pose_offset\""));
        let mut obs = vec![0f32; imitation::OBS_DIM];
        t.reset(Some(1), &mut obs);
        assert!(obs.iter().all(|x| x.is_finite()));
        let mut steps = 0;
        loop {
            let r = t.step(&[0.0; 12], &mut obs);
            steps += 1;
            let terms = t.reward_terms();
            assert_eq!(terms.len(), 5);
            let sum: f64 = terms.iter().map(|(_, v)| v).sum();
            assert!((sum - r.reward).abs() < 1e-12 && (0.0..=1.0).contains(&r.reward), "{terms:?}");
            let root = t.physics().unwrap().qpos();
            let drift = (t.reference().frame.pos[0] - root[0]).hypot(t.reference().frame.pos[1] - root[1]);
            if sync {
                assert!(drift < 0.7, "drift {drift} with the re-sync");
            }
            if r.done() {
                assert_eq!(r.terminated, !sync, "sync {sync}: steps {steps}");
                assert!(steps <= max_steps, "sync {sync}: steps {steps}");
                break;
            }
        }
        let m = t.episode_metrics();
        assert_eq!(m[1], ("survival_steps", steps as f64));
        assert!(m[0].1 > 0.0 && m[0].1 < 1.0, "{m:?}");
        println!("cycle_sync {sync}: {steps} steps, mean reward {:.3}", m[0].1);
    }
}

#[test]
fn a_corrupt_or_missing_clip_is_refused_naming_the_fix() {
    let good = imitation::clip_path("");
    let text = std::fs::read_to_string(&good).expect("the set-up's clip (run ./wb setup)");
    assert!(imitation::load_clip(&good).is_ok());
    let dir = std::env::temp_dir().join(format!("imitation-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    // One digit changed: still valid JSON of the right shape, but not the pinned clip.
    let bad = dir.join("dog_pace.txt");
    std::fs::write(&bad, text.replacen("0.43701", "0.43702", 1)).unwrap();
    for err in [
        imitation::load_clip(&bad).unwrap_err().to_string(),
        Imitation::from_params(&params(&format!("clip_path = {:?}", bad.display().to_string())))
            .err()
            .unwrap()
            .to_string(),
    ] {
        assert!(err.contains("sha256") && err.contains("./wb setup"), "{err}");
    }
    let err = imitation::load_clip(&dir.join("missing.txt")).unwrap_err().to_string();
    assert!(err.contains("cannot be read") && err.contains("./wb setup"), "{err}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn save_and_load_resume_bitwise() {
    let mut t = task("");
    let mut obs = vec![0f32; imitation::OBS_DIM];
    t.reset(Some(7), &mut obs);
    let action = |k: usize| -> Vec<f32> { (0..12).map(|j| ((k * 7 + j) as f32 * 0.37).sin() * 0.3).collect() };
    // Past a cycle start (0.63 s), so the origin re-sync is part of the saved state.
    for k in 0..40 {
        if t.step(&action(k), &mut obs).done() {
            t.reset(None, &mut obs);
        }
    }
    let saved = t.save_state();
    let run = |t: &mut Imitation| -> Vec<(Vec<f32>, f64, Vec<f64>)> {
        let mut obs = vec![0f32; imitation::OBS_DIM];
        (40..80)
            .map(|k| {
                let r = t.step(&action(k), &mut obs);
                if r.done() {
                    t.reset(None, &mut obs);
                }
                (obs.clone(), r.reward, t.last_reward_terms().to_vec())
            })
            .collect()
    };
    let a = run(&mut t);
    let mut fresh = task("");
    fresh.load_state(&saved).unwrap();
    let b = run(&mut fresh);
    for (k, (x, y)) in a.iter().zip(&b).enumerate() {
        assert_eq!(
            x.0.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
            y.0.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
            "obs at {k}"
        );
        assert_eq!((x.1.to_bits(), &x.2), (y.1.to_bits(), &y.2), "reward at {k}");
    }
    assert_eq!(fresh.save_state(), t.save_state());
}

#[test]
fn a_bad_task_key_is_named() {
    let err = Imitation::from_params(&params("ref_state_init_prb = 0.5")).err().unwrap().to_string();
    assert!(err.contains("ref_state_init_prb"), "{err}");
    let err = Imitation::from_params(&params("reward_weights = { poze = 1.0 }")).err().unwrap().to_string();
    assert!(err.contains("poze"), "{err}");
    let err = Imitation::from_params(&params("ref_state_init_prob = 2.0")).err().unwrap().to_string();
    assert!(err.contains("ref_state_init_prob"), "{err}");
    // Through the registry the task builds with its defaults, observation 45 + 4 × 19.
    let t = tasks::make("imitation").unwrap();
    assert_eq!((t.spec().obs_dim(), t.spec().act_dim(), t.spec().max_episode_steps), (121, 12, 1000));
    assert_eq!(tasks::registry::info("imitation").unwrap().family, "motion_imitation");
}

/// The mean per-step reward of a zero action over the first 25 steps from the reference.
fn zero_action_reward(mode: &str) -> f64 {
    let mut t = task(&format!("domain_randomization = false\nref_state_init_prob = 1.0\naction = \"{mode}\""));
    let mut obs = vec![0f32; imitation::OBS_DIM];
    t.reset(Some(3), &mut obs);
    let rewards: Vec<f64> = (0..25).map(|_| t.step(&[0.0; 12], &mut obs).reward).collect();
    rewards.iter().sum::<f64>() / rewards.len() as f64
}

#[test]
fn in_residual_mode_a_zero_action_follows_the_clip() {
    let (residual, offset) = (zero_action_reward("residual"), zero_action_reward("pose_offset"));
    // Centred on the reference the PD tracks the clip open-loop for a moment; centred on home
    // the legs snap back to the standing pose, far from it.
    assert!(residual > 0.3 && residual > 2.0 * offset, "residual {residual}, pose offset {offset}");
    let err = Imitation::from_params(&params("action = \"mirror\"")).err().unwrap().to_string();
    assert!(err.contains("residual"), "{err}");
}
