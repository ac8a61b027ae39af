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
            let mut t =
                Trainer::new(task, PpoConfig { n_envs: 2, ..small() }, methods::Method::vanilla(), seed).unwrap();
            let metrics = t.run(1024, &mut |_| {}).unwrap();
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
    let mut trainer = Trainer::new("pendulum", PpoConfig::default(), methods::Method::vanilla(), 0).unwrap();
    trainer.run(150_000, &mut |_| {}).unwrap();
    let episodes = 20;
    let trained = eval::evaluate(&trainer.policy, "pendulum", 0, episodes).unwrap();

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
