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
