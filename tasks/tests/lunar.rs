//! The `lunar` task against Gymnasium's LunarLanderContinuous: its own heuristic lander, ported,
//! lands with about the return docs/tasks.md §1.4.2 measured on Box2D and on its Python prototype of
//! the re-creation; the reward terms sum to the reward and are Box2D's formulas; the engines push
//! the way Box2D's impulses do.

use tasks::Task;
use tasks::lunar::{Lunar, REWARD_TERMS, SLEEP_STEPS, shaping, throttle};

/// Gymnasium's `heuristic(env, s)` (box2d/lunar_lander.py), continuous branch.
fn heuristic(s: &[f32]) -> [f32; 2] {
    let s: Vec<f64> = s.iter().map(|v| *v as f64).collect();
    let angle_targ = (s[0] * 0.5 + s[2] * 1.0).clamp(-0.4, 0.4);
    let hover_targ = 0.55 * s[0].abs();
    let mut angle_todo = (angle_targ - s[4]) * 0.5 - s[5] * 1.0;
    let mut hover_todo = (hover_targ - s[1]) * 0.5 - s[3] * 0.5;
    if s[6] != 0.0 || s[7] != 0.0 {
        angle_todo = 0.0;
        hover_todo = -s[3] * 0.5;
    }
    [(hover_todo * 20.0 - 1.0).clamp(-1.0, 1.0) as f32, (-angle_todo * 20.0).clamp(-1.0, 1.0) as f32]
}

struct Episode {
    ret: f64,
    len: usize,
    landed: bool,
}

fn run_heuristic(env: &mut Lunar, seed: u64) -> Episode {
    let mut obs = env.reset_obs(Some(seed));
    let (mut ret, mut len) = (0.0, 0);
    loop {
        let (next, r, terminated, truncated) = env.step_obs(&heuristic(&obs));
        ret += r;
        len += 1;
        obs = next;
        if terminated || truncated {
            return Episode { ret, len, landed: terminated && r == 100.0 };
        }
    }
}

#[test]
fn the_heuristic_lander_lands_with_the_measured_return() {
    let mut env = Lunar::new().unwrap();
    let episodes: Vec<Episode> = (0..50).map(|seed| run_heuristic(&mut env, seed)).collect();
    let n = episodes.len() as f64;
    let mean = episodes.iter().map(|e| e.ret).sum::<f64>() / n;
    let sd = (episodes.iter().map(|e| (e.ret - mean).powi(2)).sum::<f64>() / n).sqrt();
    let landed = episodes.iter().filter(|e| e.landed).count();
    let mean_len = episodes.iter().map(|e| e.len).sum::<usize>() as f64 / n;
    println!("heuristic: {mean:.1} ± {sd:.1}, {landed}/50 landed, mean length {mean_len:.0}");
    // docs/tasks.md §1.4.2, 50 episodes: 278.5 ± 16.9 on its Python prototype (leg ranges [0.4, 0.9],
    // engines as velocity jumps; this model differs, src/lunar.rs deltas 3 and 4), 284.5 ± 17.0 on
    // Box2D, every episode landing (asleep) after about 204 steps. This model: 284.2 ± 17.5
    // (results/lunar/NOTES.md). The standard error of a 50-episode mean is 2.4; the band is about
    // ±6 of them around the two references.
    assert!((265.0..=300.0).contains(&mean), "mean heuristic return {mean:.1} (reference 278.5 ± 16.9)");
    assert!(sd < 40.0, "sd {sd:.1}");
    assert!(landed >= 48, "{landed}/50 episodes ended asleep on the ground (+100)");
    assert!((150.0..=300.0).contains(&mean_len), "mean length {mean_len:.0} (reference 204)");
}

#[test]
fn the_reward_terms_sum_to_the_reward_and_follow_box2d_s_formulas() {
    let mut env = Lunar::new().unwrap();
    assert_eq!(env.spec().reward_terms, REWARD_TERMS);
    let (mut crashes, mut landings, mut steps) = (0, 0, 0);
    for seed in 0..20u64 {
        let mut prev = env.reset_obs(Some(seed));
        // Half the episodes fly the heuristic, half a random-ish policy that crashes.
        let mut k = 0u64;
        loop {
            k += 1;
            let a = if seed % 2 == 0 {
                heuristic(&prev)
            } else {
                let x = ((k * 7919 + seed * 104729) % 1000) as f32 / 500.0 - 1.0;
                [x, -x * 0.8]
            };
            let (obs, r, terminated, truncated) = env.step_obs(&a);
            let terms = env.last_reward_terms().to_vec();
            let sum: f64 = terms.iter().sum();
            assert!((sum - r).abs() < 1e-9, "seed {seed} step {k}: terms {terms:?} sum {sum} reward {r}");
            steps += 1;
            if terminated {
                let landed = env.is_asleep();
                let expected = if landed { [0.0, 0.0, 0.0, 0.0, 100.0] } else { [0.0, 0.0, 0.0, -100.0, 0.0] };
                assert_eq!(terms, expected, "an ending replaces the step's reward");
                if landed {
                    landings += 1;
                } else {
                    assert!(env.crashed() || obs[0].abs() >= 1.0, "a -100 ending is a crash or out of bounds");
                    crashes += 1;
                }
                break;
            }
            // Not an ending: shaping difference and the engine costs, from the observations.
            let t = throttle(&a);
            let expected = [shaping(&obs) - shaping(&prev), -0.3 * t.main, -0.03 * t.side, 0.0, 0.0];
            for (i, (got, want)) in terms.iter().zip(expected).enumerate() {
                assert!((got - want).abs() < 1e-6, "seed {seed} step {k} {}: {got} vs {want}", REWARD_TERMS[i]);
            }
            if truncated {
                break;
            }
            prev = obs;
        }
    }
    assert!(crashes > 0 && landings > 0, "both endings were exercised: {crashes} crashes, {landings} landings");
    assert!(steps > 1000);
}

#[test]
fn the_throttle_mapping_is_gymnasium_s() {
    let t = throttle(&[0.0, 0.5]);
    assert_eq!((t.main, t.side), (0.0, 0.0), "main on only above 0, side only beyond ±0.5");
    let t = throttle(&[0.2, -0.7]);
    assert!((t.main - 0.6).abs() < 1e-6 && (t.side - 0.7).abs() < 1e-6 && t.side_direction == -1.0);
    let t = throttle(&[3.0, 3.0]);
    assert_eq!((t.main, t.side, t.side_direction), (1.0, 1.0, 1.0), "actions are clipped to [-1, 1]");
}

#[test]
fn the_engines_push_like_box2d_s_impulses() {
    let mut env = Lunar::new().unwrap();
    let level = |env: &mut Lunar, a: [f32; 2]| {
        let obs0 = env.reset_obs(Some(3));
        let (obs, ..) = env.step_obs(&a);
        (obs0, obs)
    };
    // Free fall for one step: vy drops by g·dt = 0.2 m/s, i.e. 0.2·(H/2)/50 = 0.0267 in obs units.
    let (o0, o1) = level(&mut env, [-1.0, 0.0]);
    let fall = (o1[3] - o0[3]) as f64;
    assert!((fall + 0.2 * 6.6667 / 50.0).abs() < 2e-3, "free-fall Δvy {fall}");
    // Full main engine: an impulse of 13·(4/30 ± 2/30) ≈ 1.73 N·s on 4.82 kg, Δv ≈ +0.36 m/s
    // against gravity's −0.2 (the hull's mass alone takes it, as in Box2D).
    let (o0, o1) = level(&mut env, [1.0, 0.0]);
    let dv = (o1[3] - o0[3]) as f64 * 50.0 / 6.6667 + 0.2;
    assert!((0.15..0.6).contains(&dv), "main engine Δvy {dv} m/s");
    // a1 > 0.5 fires the engine whose impulse points along +x, at a point 14/30 m above the
    // origin, so above the centroid: it pushes the lander right and turns it clockwise. a1 < −0.5
    // is the mirror.
    let (_, right) = level(&mut env, [-1.0, 1.0]);
    let (_, left) = level(&mut env, [-1.0, -1.0]);
    let (_, none) = level(&mut env, [-1.0, 0.0]);
    assert!(
        right[2] > none[2] && left[2] < none[2],
        "side engines push sideways: {} {} {}",
        right[2],
        none[2],
        left[2]
    );
    assert!(right[5] < none[5] && left[5] > none[5], "and turn opposite ways: {} {} {}", right[5], none[5], left[5]);
}

#[test]
fn a_lander_at_rest_sleeps_after_half_a_second() {
    // Fly the heuristic to a landing and count the still steps before the +100.
    let mut env = Lunar::new().unwrap();
    // Box2D's b2_timeToSleep is 0.5 s.
    assert_eq!(SLEEP_STEPS as f64 * env.spec().control_dt, 0.5, "0.5 s of control steps");
    let mut obs = env.reset_obs(Some(1));
    let mut still_run = 0usize;
    loop {
        let (next, r, terminated, truncated) = env.step_obs(&heuristic(&obs));
        still_run = if env.still_steps() > 0 { still_run + 1 } else { 0 };
        obs = next;
        if terminated || truncated {
            assert_eq!(r, 100.0, "it lands");
            assert_eq!(still_run, SLEEP_STEPS, "asleep after exactly {SLEEP_STEPS} still steps");
            break;
        }
    }
}

/// A lander dropped level from 0.66 m onto flat ground at y = 1, engines off, against the same
/// scene on Box2D (`results/lunar/scripts/legs_rest.py`, `pulse_rest.py`): it stands with its
/// origin at 1.6328 and sleeps at step 39; one full side-engine pulse at step 30 moves the sleep
/// to step 55. Box2D's leg limits count from the joints' reference angles (∓0.05 rad); read as
/// the legs' own angles the feet splay wider, and the lander stood at 1.571.
#[test]
fn a_lander_stands_and_sleeps_on_flat_ground_as_on_box2d() {
    let asleep_at = |pulse_at: Option<usize>| {
        let mut env = Lunar::new().unwrap();
        env.reset_obs(Some(0));
        env.set_terrain([1.0; 11]);
        env.place(10.0, 1.66, 0.0);
        for k in 0..200 {
            let a1 = if pulse_at == Some(k) { 1.0 } else { 0.0 };
            let (_, r, terminated, _) = env.step_obs(&[-1.0, a1]);
            if terminated {
                assert_eq!(r, 100.0, "it lands");
                return (k, env.physics().unwrap().qpos()[1]);
            }
        }
        panic!("never slept");
    };
    let (k, z) = asleep_at(None);
    assert!((z - 1.6328).abs() < 0.003, "stands with its origin at {z:.4} (Box2D 1.6328)");
    assert!((37..=41).contains(&k), "asleep at step {k} (Box2D 39)");
    let (k, _) = asleep_at(Some(30));
    assert!((53..=57).contains(&k), "a pulse at step 30: asleep at step {k} (Box2D 55)");
}

/// Box2D restarts the sleep time only when a body moves: an engine's impulse wakes a sleeping
/// body but does not keep an awake one from sleeping. A full side engine from the start
/// (`results/lunar/scripts/slope_policy.py DEG 0.7 side`, the lander set down turned to the
/// slope): on flat ground it slides the lander off the world (−100 at step 221 on Box2D); on an
/// 11.5° slope, steeper than the legs' friction holds (8°), it pins the lander against the
/// slope, and Box2D puts it to sleep at step 60. Most time-outs of trained landers were this
/// scene while any engine firing kept the lander awake (results/lunar/NOTES.md).
#[test]
fn a_lander_pinned_by_an_engine_sleeps_as_on_box2d() {
    let end = |degrees: f64| {
        let mut env = Lunar::new().unwrap();
        env.reset_obs(Some(0));
        let slope = degrees.to_radians().tan();
        env.set_terrain(std::array::from_fn(|c| 1.0 + 2.0 * c as f64 * slope));
        env.place(10.0, 1.0 + 10.0 * slope + 0.7, degrees.to_radians());
        env.step_obs(&[-1.0, 0.0]);
        for k in 0..1000 {
            let (_, r, terminated, _) = env.step_obs(&[-1.0, 1.0]);
            if terminated {
                return (k, r);
            }
        }
        panic!("{degrees}°: no ending in 1000 steps");
    };
    let (k, r) = end(11.5);
    assert!(r == 100.0 && (45..=75).contains(&k), "pinned on 11.5°: {r} at step {k} (Box2D +100 at 60)");
    let (k, r) = end(0.0);
    assert!(r == -100.0 && (200..=240).contains(&k), "flat: {r} at step {k} (Box2D −100 at 221, slid off)");
}

/// A lander at rest on a 6° slope while a side engine fires, against the same scene on Box2D
/// (`results/lunar/scripts/slope_rest.py 6 0.66 1`: placed level 0.66 m above the slope at x = 10
/// with its legs on their limits, 100 steps engines off, then 150 steps of a1 = +1). Box2D: both
/// legs down in 150 of 150 steps, the hull at 0.104 rad spinning at most 0.0024 rad/s, and the
/// lander slides 0.083 m up the slope. Engine impulses written straight into the hull's velocity
/// (the first version) gave 139 of 150, 0.072 rad/s and 0.193 m, as MuJoCo's soft contacts
/// answer a velocity jump only over their 0.02 s time constant; landers trained on that tipped
/// over or never slept (results/lunar/NOTES.md). Delivered as forces: 146, 0.035 and 0.089.
#[test]
fn a_side_engine_firing_on_a_slope_slides_the_lander_as_box2d_s() {
    let mut env = Lunar::new().unwrap();
    env.reset_obs(Some(0));
    let slope = 6f64.to_radians().tan();
    env.set_terrain(std::array::from_fn(|c| 1.0 + 2.0 * c as f64 * slope));
    env.place(10.0, 1.0 + 10.0 * slope + 0.66, 0.0);
    for _ in 0..100 {
        let (_, _, terminated, _) = env.step_obs(&[-1.0, 0.0]);
        assert!(!terminated, "the lander settles on the slope");
    }
    let q = |env: &Lunar| env.physics().unwrap().qpos().to_vec();
    let (x0, th0) = (q(&env)[0], q(&env)[2]);
    assert!((th0 - 0.104).abs() < 0.02, "resting tilt {th0} (Box2D 0.104)");
    let (mut both_down, mut max_spin) = (0, 0f64);
    for _ in 0..150 {
        let (obs, _, terminated, _) = env.step_obs(&[-1.0, 1.0]);
        assert!(!terminated, "no crash");
        both_down += (obs[6] > 0.0 && obs[7] > 0.0) as usize;
        max_spin = max_spin.max((obs[5] as f64 * 2.5).abs());
    }
    let (x1, th1) = (q(&env)[0], q(&env)[2]);
    println!(
        "side engine on 6°: both legs down {both_down}/150, max spin {max_spin:.4} rad/s, slid {:.3} m, tilt {th0:.3} -> {th1:.3}",
        x1 - x0
    );
    assert!(both_down >= 143, "both legs stay down: {both_down}/150 steps (Box2D 150)");
    assert!(max_spin < 0.05, "little spin after a step: {max_spin} rad/s (Box2D 0.0024)");
    assert!((th1 - th0).abs() < 0.01, "the tilt holds: {th0} -> {th1}");
    assert!((0.05..0.13).contains(&(x1 - x0)), "slides {:.3} m up the slope (Box2D 0.083)", x1 - x0);
}
