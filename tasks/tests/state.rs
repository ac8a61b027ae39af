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

/// The Go1 tasks keep their episode as serde data; a state in the old flat form (the episode's
/// numbers appended to the robot's) is refused with the way out, and so is a damaged episode.
#[test]
fn go1_episode_states_of_the_old_form_or_damaged_are_refused_clearly() {
    for name in ["velocity", "handstand", "imitation"] {
        let mut t = tasks::make(name).unwrap();
        t.reset_obs(Some(1));
        let saved = t.save_state();
        assert!(saved.task.is_some(), "{name} saves its episode as serde data");

        let mut flat = saved.clone();
        flat.task = None;
        flat.extra.extend([0.0; 20]);
        let err = t.load_state(&flat).unwrap_err().to_string();
        assert!(err.contains(name) && err.contains("flat list") && err.contains("train again"), "{name}: {err}");

        let mut damaged = saved.clone();
        damaged.task = Some(serde_json::json!({ "fell": "yes" }));
        let err = t.load_state(&damaged).unwrap_err().to_string();
        assert!(err.contains("episode state does not parse"), "{name}: {err}");

        t.load_state(&saved).unwrap();
    }
}
