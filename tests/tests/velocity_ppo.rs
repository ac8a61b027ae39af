//! The robotics PPO on the velocity task: every method combination runs, and a short run
//! resumes bitwise from a checkpoint (policy, optimiser, normaliser, envs with their DR draws).

use methods::{Architecture, Family, Method, MethodParams, Regularizer};
use tasks::TaskParams;
use workbench::ppo::{PpoConfig, Trainer};

/// The velocity task with short episodes, so resets (and new DR draws) happen inside a rollout;
/// `privileged` gives the critic its own observation.
fn velocity_with(privileged: bool) -> TaskParams {
    let mut p = TaskParams::named("velocity");
    p.options = format!("episode_s = 0.2\nprivileged_critic = {privileged}").parse().unwrap();
    p
}

fn small() -> PpoConfig {
    PpoConfig { n_envs: 2, n_steps: 12, ..PpoConfig::robotics() }
}

#[test]
fn all_twelve_combinations_run_a_velocity_iteration_without_nan() {
    for (i, a) in Architecture::ALL.into_iter().enumerate() {
        for r in Regularizer::built_in() {
            let label = format!("{}+{}", a.name(), r.name());
            let params = MethodParams::paper(Family::Velocity);
            let (method, _) = Method::new(&label, params).unwrap();
            // Half the architectures with a privileged critic (L2C2's critic term is 0 there).
            let mut t = Trainer::new(&velocity_with(i % 2 == 1), small(), method, 3).unwrap();
            let m = t.iterate().unwrap();
            assert!(m.loss.is_finite() && m.value_loss.is_finite() && m.approx_kl.is_finite(), "{label}: {m:?}");
            assert!(m.method.values().all(|v| v.is_finite()), "{label}: {:?}", m.method);
            assert!(m.reward_terms.contains_key("reward/tracking_lin_vel"), "{label}: terms not logged");
            assert_eq!(m.physics_warnings, 0, "{label}");
        }
    }
}

#[test]
fn a_short_velocity_run_resumes_bitwise() {
    for privileged in [false, true] {
        resumes_bitwise(&velocity_with(privileged));
    }
}

fn resumes_bitwise(velocity: &TaskParams) {
    let velocity = || velocity.clone();
    let tmp = tempfile::tempdir().unwrap();
    let method = Method::vanilla();
    let cfg = small();
    let per = cfg.n_envs * cfg.n_steps;
    let mut straight = Trainer::new(&velocity(), cfg.clone(), method.clone(), 4).unwrap();
    let all = straight.run(4 * per, &mut |_, _| Ok(())).unwrap();
    assert!(all.last().unwrap().episodes > 0, "episodes should end inside the run");
    let mut first = Trainer::new(&velocity(), cfg.clone(), method.clone(), 4).unwrap();
    first.run(2 * per, &mut |_, _| Ok(())).unwrap();
    first.save_checkpoint(&tmp.path().join("c")).unwrap();
    drop(first);
    let mut resumed = Trainer::new(&velocity(), cfg, method, 99).unwrap();
    resumed.load_checkpoint(&tmp.path().join("c")).unwrap();
    let rest = resumed.run(4 * per, &mut |_, _| Ok(())).unwrap();
    let bits = |m: &[workbench::ppo::IterationMetrics]| -> Vec<(u64, u64, u64)> {
        m.iter().map(|m| (m.loss.to_bits(), m.ep_return_mean.to_bits(), m.learning_rate.to_bits())).collect()
    };
    assert_eq!(bits(&all[2..]), bits(&rest));
    assert_eq!(straight.env.save_state(), resumed.env.save_state(), "env states (with DR draws) differ");
    assert_eq!(straight.policy.obs_norm, resumed.policy.obs_norm);
    assert_eq!(straight.policy.critic_obs_norm, resumed.policy.critic_obs_norm);
    if velocity().options["privileged_critic"].as_bool() == Some(true) {
        assert_eq!(straight.policy.critic_obs_dim, Some(tasks::velocity::CRITIC_OBS_DIM));
        assert!(straight.policy.critic_obs_norm.is_some());
    }
}

#[test]
fn with_a_zero_learning_rate_the_update_sees_the_rollout_policy() {
    // Nothing (lr 1e-12) moves the policy, so the update's log-probabilities are the rollout's: KL 0 and
    // no clipped ratio. A mismatch here (normaliser, train-mode forward, stored means) would
    // show as a KL that no learning rate explains.
    let cfg =
        PpoConfig { learning_rate: 1e-12, lr_schedule: workbench::ppo::LrSchedule::Constant, ent_coef: 0.0, ..small() };
    let mut t = Trainer::new(&velocity_with(false), cfg, Method::vanilla(), 3).unwrap();
    for _ in 0..2 {
        let m = t.iterate().unwrap();
        assert!(m.approx_kl.abs() < 1e-6 && m.clip_fraction == 0.0, "kl {} clip {}", m.approx_kl, m.clip_fraction);
    }
}
