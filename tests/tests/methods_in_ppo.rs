//! Every architecture × regulariser inside the real PPO loop.

use methods::{Architecture, Method, MethodParams, Regularizer};
use workbench::policy::Policy;
use workbench::ppo::{PpoConfig, Trainer};

fn small() -> PpoConfig {
    PpoConfig { n_steps: 128, batch_size: 64, n_epochs: 2, n_envs: 2, ..PpoConfig::default() }
}

fn method(a: Architecture, r: Regularizer) -> Method {
    Method::new(&format!("{}+{}", a.name(), r.name()), MethodParams::default()).unwrap().0
}

#[test]
fn all_twelve_combinations_train_without_nan_and_reload_identically() {
    let tmp = tempfile::tempdir().unwrap();
    let obs: Vec<f32> = (0..30).map(|i| ((i as f32) * 0.37).sin() * 2.0).collect();
    for a in Architecture::ALL {
        for r in Regularizer::built_in() {
            let label = format!("{}+{}", a.name(), r.name());
            let m = method(a, r);
            let mut t = Trainer::new(&tasks::TaskParams::named("pendulum"), small(), m.clone(), 1).unwrap();
            let metrics = t.run(3 * 256, &mut |_, _| Ok(())).unwrap();
            for it in &metrics {
                assert!(it.loss.is_finite() && it.policy_loss.is_finite(), "{label}: non-finite loss");
                assert!(it.method.values().all(|v| v.is_finite()), "{label}: {:?}", it.method);
            }
            let last = metrics.last().unwrap();
            let has = |key: &str| last.method.contains_key(key);
            match r.name() {
                "caps" => assert!(has("caps_temporal") && has("caps_spatial"), "{label}"),
                "l2c2" => assert!(has("l2c2_actor") && has("l2c2_critic"), "{label}"),
                "none" => assert!(!last.method.keys().any(|k| k.starts_with("caps") || k.starts_with("l2c2"))),
                other => panic!("{label}: no check for the regulariser {other}"),
            }
            match a {
                Architecture::Lipsnet => {
                    assert!(last.method.contains_key("lipsnet_k_loss") && last.method.contains_key("lipsnet_k_mean"))
                }
                Architecture::LiuLipschitz => {
                    for key in ["liu_lipschitz_loss", "liu_clip_frac_0", "liu_clip_frac_1", "liu_clip_frac_out"] {
                        assert!(last.method.contains_key(key), "{label}: no {key} in {:?}", last.method.keys())
                    }
                }
                Architecture::LocalSn => assert!(last.method.contains_key("sn_sigma")),
                Architecture::Mlp => {}
            }

            let path = tmp.path().join(format!("{label}.safetensors"));
            t.policy.save(&path).unwrap();
            let mut other_rng = <methods::Rng as rand::SeedableRng>::seed_from_u64(99);
            let mut loaded = Policy::new(3, 1, &small(), m.architecture, &m.params, &mut other_rng).unwrap();
            loaded.load(&path).unwrap();
            let x = t.policy.obs_tensor(&obs).unwrap();
            let bits = |p: &Policy| -> (Vec<u32>, Vec<u32>) {
                let mean: Vec<f32> = p.actor.forward(&x, false).unwrap().flatten_all().unwrap().to_vec1().unwrap();
                let value: Vec<f32> = p.value(&x, false).unwrap().to_vec1().unwrap();
                (mean.iter().map(|v| v.to_bits()).collect(), value.iter().map(|v| v.to_bits()).collect())
            };
            assert_eq!(bits(&t.policy), bits(&loaded), "{label}: reloaded policy differs");
            // And a training-mode forward agrees too (Local SN's power-iteration state came along).
            let train_a: Vec<f32> = t.policy.actor.forward(&x, true).unwrap().flatten_all().unwrap().to_vec1().unwrap();
            let train_b: Vec<f32> = loaded.actor.forward(&x, true).unwrap().flatten_all().unwrap().to_vec1().unwrap();
            assert_eq!(train_a, train_b, "{label}: training forward after reload differs");
        }
    }
}

#[test]
fn successor_pairs_for_caps_never_cross_an_episode_boundary() {
    // 2 envs × 300 steps with 200-step episodes: every env crosses a boundary.
    let cfg = PpoConfig { n_steps: 300, n_envs: 2, ..small() };
    let mut t =
        Trainer::new(&tasks::TaskParams::named("pendulum"), cfg, method(Architecture::Mlp, Regularizer::CAPS), 0)
            .unwrap();
    let ro = t.collect_rollout().unwrap();
    let (n, d, envs) = (ro.dones.len(), 3, 2);
    let mut boundaries = 0;
    for i in 0..n {
        let next = &ro.next_obs[i * d..(i + 1) * d];
        if i + envs >= n {
            continue;
        }
        let following = &ro.obs[(i + envs) * d..(i + envs + 1) * d];
        if ro.dones[i] {
            // The pair is masked (not_done = 0), and what is stored is the episode's last state,
            // not the next episode's reset state.
            boundaries += 1;
            assert_ne!(next, following, "row {i}: a done row must not pair with the reset state");
        } else {
            assert_eq!(next, following, "row {i}: a live row pairs with its env's next state");
        }
    }
    assert_eq!(boundaries, 2, "each env ends exactly one episode in 300 steps");
}
