//! Cross-crate behaviour of whole training runs: bitwise reproducibility and learning.

use rand::{Rng, SeedableRng};
use workbench::eval;
use workbench::ppo::{PpoConfig, Trainer};

fn small() -> PpoConfig {
    PpoConfig { n_steps: 256, batch_size: 64, n_epochs: 2, ..PpoConfig::default() }
}

fn params_bytes(t: &Trainer) -> Vec<Vec<u32>> {
    t.policy
        .params
        .named()
        .iter()
        .map(|(_, v)| {
            v.as_tensor().flatten_all().unwrap().to_vec1::<f32>().unwrap().iter().map(|x| x.to_bits()).collect()
        })
        .collect()
}

#[test]
fn identical_runs_are_bitwise_equal_and_seeds_differ() {
    for task in ["pendulum", "reacher"] {
        let run = |seed| {
            let mut t = Trainer::new(
                &tasks::TaskParams::named(task),
                PpoConfig { n_envs: 2, ..small() },
                methods::Method::vanilla(),
                seed,
            )
            .unwrap();
            let metrics = t.run(1024, &mut |_, _| Ok(())).unwrap();
            let losses: Vec<u64> = metrics.iter().map(|m| m.loss.to_bits()).collect();
            (params_bytes(&t), losses)
        };
        let (a, b, c) = (run(5), run(5), run(6));
        assert_eq!(a, b, "{task}: same seed must give a bitwise-identical run");
        assert_ne!(a.0, c.0, "{task}: a different seed must give a different run");
    }
}

#[test]
fn vanilla_ppo_on_pendulum_clearly_beats_a_random_policy() {
    // SB3 defaults, the paper's 150k-step budget, seed 0 (about 20 s in release).
    let mut trainer =
        Trainer::new(&tasks::TaskParams::named("pendulum"), PpoConfig::default(), methods::Method::vanilla(), 0)
            .unwrap();
    trainer.run(150_000, &mut |_, _| Ok(())).unwrap();
    let episodes = 20;
    let trained = eval::evaluate(&trainer.policy, &tasks::TaskParams::named("pendulum"), 0, episodes).unwrap();

    // A uniform random policy on the same evaluation seeds.
    let mut task = tasks::make("pendulum").unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    let mut random_returns = Vec::new();
    for k in 0..episodes {
        let mut obs = task.reset_obs(Some(workbench::seeds::eval_episode_seed(0, k)));
        let mut ret = 0.0;
        loop {
            let r = task.step(&[rng.random_range(-2.0..2.0)], &mut obs);
            ret += r.reward;
            if r.done() {
                break;
            }
        }
        random_returns.push(ret);
    }
    let (random_mean, _) = eval::mean_std(&random_returns);
    assert!(
        trained.return_mean > random_mean + 200.0,
        "trained {:.1} vs random {:.1}: PPO did not learn",
        trained.return_mean,
        random_mean
    );
    assert!(trained.sm_mean.is_finite() && trained.sm_mean > 0.0);
}

#[test]
fn a_run_resumed_from_a_checkpoint_ends_bitwise_like_an_uninterrupted_one() {
    let tmp = tempfile::tempdir().unwrap();
    for (task, method) in [("pendulum", "vanilla"), ("ant", "local_sn+caps"), ("reacher", "lipsnet+l2c2")] {
        let cfg = PpoConfig { n_envs: 2, n_steps: 64, ..small() };
        let method = methods::Method::new(method, methods::MethodParams::default()).unwrap().0;
        let total = 6 * 128;
        let mut straight = Trainer::new(&tasks::TaskParams::named(task), cfg.clone(), method.clone(), 3).unwrap();
        let all = straight.run(total, &mut |_, _| Ok(())).unwrap();

        let mut first = Trainer::new(&tasks::TaskParams::named(task), cfg.clone(), method.clone(), 3).unwrap();
        first.run(3 * 128, &mut |_, _| Ok(())).unwrap();
        let dir = tmp.path().join(task);
        first.save_checkpoint(&dir).unwrap();
        drop(first);
        // A fresh process would build the trainer from the config (another seed: everything
        // that matters must come from the checkpoint).
        let mut resumed = Trainer::new(&tasks::TaskParams::named(task), cfg, method, 999).unwrap();
        resumed.load_checkpoint(&dir).unwrap();
        let rest = resumed.run(total, &mut |_, _| Ok(())).unwrap();

        assert_eq!(params_bytes(&straight), params_bytes(&resumed), "{task}: parameters differ after resume");
        let losses = |m: &[workbench::ppo::IterationMetrics]| {
            m.iter().map(|m| (m.loss.to_bits(), m.ep_return_mean.to_bits())).collect::<Vec<_>>()
        };
        assert_eq!(losses(&all[3..]), losses(&rest), "{task}: iterations after the checkpoint differ");
    }
}
