//! How a run's seed fans out, so training and evaluation never share an episode seed.
//!
//! Training env `i` of run seed `s` is reset once with `s·2^16 + i` and then continues its own
//! stream; evaluation episode `k` uses `2^63 + s·2^24 + k`. The top bit separates the two
//! ranges for every seed below 2^39.

/// Largest run seed for which the ranges stay apart.
pub const MAX_SEED: u64 = (1 << 39) - 1;

pub fn train_env_seed(seed: u64, env: usize) -> u64 {
    (seed << 16) | env as u64
}

pub fn eval_episode_seed(seed: u64, episode: usize) -> u64 {
    (1 << 63) | (seed << 24) | episode as u64
}

/// Deployment episode `k`: the upper half of the evaluation's episode range (evaluations of
/// fewer than 2^23 episodes never meet it).
pub fn deploy_episode_seed(seed: u64, episode: usize) -> u64 {
    eval_episode_seed(seed, (1 << 23) | episode)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn training_and_evaluation_seeds_never_collide() {
        let train: std::collections::HashSet<u64> = (0..50)
            .flat_map(|s| (0..64).map(move |i| train_env_seed(s, i)))
            .chain([train_env_seed(MAX_SEED, 65535)])
            .collect();
        for s in (0..50).chain([MAX_SEED]) {
            for k in 0..1000 {
                assert!(!train.contains(&eval_episode_seed(s, k)));
            }
        }
        assert_ne!(eval_episode_seed(1, 0), eval_episode_seed(0, 1));
        let eval: std::collections::HashSet<u64> = (0..1000).map(|k| eval_episode_seed(3, k)).collect();
        assert!(
            (0..1000)
                .all(|k| !eval.contains(&deploy_episode_seed(3, k)) && !train.contains(&deploy_episode_seed(3, k)))
        );
    }
}
