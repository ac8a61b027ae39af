//! A task restored from `save_state` mid-episode continues bitwise like the original.

#[test]
fn every_task_resumes_bitwise_from_a_saved_state() {
    for info in tasks::registry() {
        let mut a = (info.make)(&tasks::TaskParams::named(info.name)).unwrap();
        let act = a.spec().act_dim();
        let action = |t: usize| -> Vec<f32> { (0..act).map(|j| ((t * 7 + j * 3) as f32 * 0.37).sin()).collect() };
        a.reset_obs(Some(42));
        for t in 0..30 {
            a.step_obs(&action(t));
        }
        let saved = a.save_state();
        let mut b = (info.make)(&tasks::TaskParams::named(info.name)).unwrap();
        b.reset_obs(Some(7)); // a different episode, overwritten by the restore
        b.load_state(&saved).unwrap();
        // Run past the time limit so resets (which draw from the restored generator) are covered.
        for t in 30..(30 + a.spec().max_episode_steps + 5) {
            let (oa, ra, ta, ca) = a.step_obs(&action(t));
            let (ob, rb, tb, cb) = b.step_obs(&action(t));
            let bits = |o: &[f32]| o.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!((bits(&oa), ra.to_bits(), ta, ca), (bits(&ob), rb.to_bits(), tb, cb), "{} step {t}", info.name);
            if ta || ca {
                a.reset_obs(None);
                b.reset_obs(None);
            }
        }
        let mut wrong = tasks::make(if info.name == "pendulum" { "ant" } else { "pendulum" }).unwrap();
        assert!(wrong.load_state(&saved).is_err(), "{}: a state of another task is refused", info.name);
    }
}

/// The robot tasks keep the robot layer's state and their episode as serde data.
#[test]
fn robot_states_are_serde_data_and_old_layouts_are_read_or_refused_clearly() {
    for name in ["velocity", "handstand", "imitation", "shadow_hand"] {
        let mut t = tasks::make(name).unwrap();
        t.reset_obs(Some(1));
        for k in 0..5 {
            t.step_obs(&vec![0.1 * k as f32; t.spec().act_dim()]);
        }
        let saved = t.save_state();
        let data = saved.task.as_ref().expect("serde data");
        assert!(
            saved.extra.is_empty() && data["robot"]["draw"].is_object() && !data["episode"].is_null(),
            "{name}: {data}"
        );

        // The layout before: the robot's values flat in `extra`, then the episode (serde for
        // the Go1 tasks, flat for the hand). It is still read, to the same state.
        let legacy = legacy_layout(&saved, name == "shadow_hand");
        let mut from_legacy = tasks::make(name).unwrap();
        from_legacy.load_state(&legacy).unwrap();
        assert_eq!(from_legacy.save_state(), saved, "{name}: the old layout reads to the same state");

        if name != "shadow_hand" {
            // Older still (a Go1 episode flat after the robot's values): refused with the way out.
            let mut flat = legacy.clone();
            flat.task = None;
            flat.extra.extend([0.0; 20]);
            let err = t.load_state(&flat).unwrap_err().to_string();
            assert!(
                err.contains(name) && err.contains("20 flat values") && err.contains("train again"),
                "{name}: {err}"
            );
        }

        let mut damaged = saved.clone();
        damaged.task.as_mut().unwrap()["episode"] = serde_json::json!({ "fell": "yes" });
        let err = t.load_state(&damaged).unwrap_err().to_string();
        assert!(err.contains(name) && err.contains("do not parse"), "{name}: {err}");
        let mut short = saved.clone();
        short.task.as_mut().unwrap()["robot"]["target"] = serde_json::json!([0.0]);
        let err = t.load_state(&short).unwrap_err().to_string();
        assert!(err.contains("target has 1 values"), "{name}: {err}");

        t.load_state(&saved).unwrap();
    }
}

/// `saved` (the serde layout) in the flat layout of earlier versions.
fn legacy_layout(saved: &tasks::TaskState, flat_episode: bool) -> tasks::TaskState {
    let data = saved.task.as_ref().unwrap();
    let (robot, episode) = (&data["robot"], &data["episode"]);
    let nums =
        |v: &serde_json::Value| -> Vec<f64> { v.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect() };
    let d = &robot["draw"];
    let mut extra = vec![d["friction"].as_f64().unwrap()];
    extra.extend(nums(&d["com_offset"]));
    extra.push(d["push_step"].as_f64().unwrap());
    extra.extend(nums(&d["push"]));
    for key in ["mass_scale", "kp_scale", "kd_scale"] {
        extra.extend(nums(&d[key]));
    }
    for p in robot["pending"].as_array().unwrap() {
        extra.extend(nums(p));
    }
    extra.extend(nums(&robot["target"]));
    extra.extend(nums(&robot["torques"]));
    let mut legacy = saved.clone();
    if flat_episode {
        // The hand's episode: goal, last action, successes, fell, rotation error sum, steps.
        extra.extend(nums(&episode["goal"]));
        extra.extend(nums(&episode["last_action"]));
        extra.push(episode["successes"].as_f64().unwrap());
        extra.push(if episode["fell"].as_bool().unwrap() { 1.0 } else { 0.0 });
        extra.push(episode["rot_error_sum"].as_f64().unwrap());
        extra.push(episode["steps"].as_f64().unwrap());
        legacy.task = None;
    } else {
        legacy.task = Some(episode.clone());
    }
    legacy.extra = extra;
    legacy
}
