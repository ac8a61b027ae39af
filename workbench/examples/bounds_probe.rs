//! The forces on a trained actor's mean past its action bounds: how hard PPO's surrogate pushes
//! the mean further out, how hard rl_games' bounds loss pulls it back, and how noisy the push is
//! at the run's minibatch size and at rl_games' 32,768.
//!
//! `cargo run --release -p workbench --example bounds_probe -- RUN_DIR [ROLLOUTS]`
//!
//! With the policy held fixed, it collects ROLLOUTS rollouts (default 38, one 600-step episode
//! at 16 steps a rollout) under the run's own PPO config: envs, steps, GAE and advantage
//! normalisation. Then it takes gradients with respect to every policy parameter:
//! - `g_b`, of the unweighted bounds loss over all samples. The pull of weight c is c·|g_b|
//!   along `ĝ_b = g_b/|g_b|`.
//! - `g_s`, of the clipped surrogate at ratio 1 (the first minibatch of an update), over all
//!   samples and over each of the run's minibatches (each rollout shuffled and split, as
//!   `Trainer::update` splits it).
//!
//! It prints `s = ⟨g_s, ĝ_b⟩`, with its standard error over the minibatches. Gradient descent on `c·B + L_s` lowers the bounds loss B in
//! expectation only if `c > c* = −s/|g_b|`, so c* is the weight that balances the surrogate's
//! systematic push. The noise of `s` over minibatches, divided by |g_b|, is the weight whose
//! pull equals one standard deviation of that noise. This is a first-order (SGD) picture: it
//! ignores Adam's per-parameter scaling and the gradient-norm clip.

use anyhow::{Context, Result};
use candle_core::backprop::GradStore;
use candle_core::{Device, Tensor};
use rand::SeedableRng;
use rand::seq::SliceRandom;
use workbench::ppo::AdvantageNorm;
use workbench::{Trainer, ppo, run};

/// rl_games' minibatch in IsaacGymEnvs' `ShadowHandPPO.yaml`.
const RL_GAMES_MINIBATCH: usize = 32_768;

fn main() -> Result<()> {
    let mut args = std::env::args().skip(1);
    let usage = "usage: bounds_probe RUN_DIR [ROLLOUTS]";
    let dir = args.next().context(usage)?;
    let rollouts: usize = args.next().map(|s| s.parse()).transpose().context(usage)?.unwrap_or(38);
    anyhow::ensure!(
        rollouts >= 2,
        "ROLLOUTS must be at least 2, for the spread over minibatches (38 cover a 600-step episode)"
    );
    let loaded = run::load(std::path::Path::new(&dir))?;
    let (method, _) = loaded.config.resolved_method()?;
    let mut trainer = Trainer::new(&loaded.config.task, loaded.config.ppo.clone(), method, loaded.config.seed)?;
    trainer.policy = loaded.policy;
    let (frozen_norm, frozen_critic_norm) = (trainer.policy.obs_norm.clone(), trainer.policy.critic_obs_norm.clone());
    let (centre, half_range) = ppo::bounds_scale(&trainer.env.spec().action)?;
    let (d, a) = (trainer.policy.obs_dim, trainer.policy.act_dim);
    let vars = trainer.policy.params.vars();
    let flat = |grads: &GradStore| -> Result<Vec<f64>> {
        let mut out = Vec::new();
        for v in &vars {
            match grads.get(v) {
                Some(g) => out.extend(g.flatten_all()?.to_vec1::<f32>()?.into_iter().map(f64::from)),
                None => out.extend(std::iter::repeat_n(0.0, v.elem_count())),
            }
        }
        Ok(out)
    };

    // Each rollout's samples, with its advantages normalised as the update normalises them.
    let mut batches = Vec::new();
    for r in 0..rollouts {
        let ro = trainer.collect_rollout()?;
        trainer.policy.obs_norm.clone_from(&frozen_norm);
        trainer.policy.critic_obs_norm.clone_from(&frozen_critic_norm);
        let adv = if trainer.cfg.normalize_advantage && trainer.cfg.advantage_norm == AdvantageNorm::Batch {
            ppo::normalize(&Tensor::from_slice(&ro.advantages, ro.advantages.len(), &Device::Cpu)?)?.to_vec1()?
        } else {
            ro.advantages.clone()
        };
        batches.push((ro.obs, ro.actions, adv));
        eprint!("\rrollout {}/{rollouts}", r + 1);
    }
    eprintln!();
    let n_total: usize = batches.iter().map(|b| b.2.len()).sum();

    // Saturation of the deterministic action over the collected states.
    let mut excess = Vec::new();
    let mut gb = vec![0f64; trainer.policy.params.count()];
    for (obs, _, adv) in &batches {
        let n = adv.len();
        let obs = Tensor::from_slice(obs, (n, d), &Device::Cpu)?;
        let mean = trainer.policy.actor.forward(&obs, true)?;
        let u = mean.broadcast_sub(&centre)?.broadcast_div(&half_range)?;
        excess.extend(u.abs()?.flatten_all()?.to_vec1::<f32>()?);
        let g = flat(&ppo::bounds_loss(&mean, &centre, &half_range)?.backward()?)?;
        for (acc, g) in gb.iter_mut().zip(g) {
            *acc += g * n as f64 / n_total as f64;
        }
    }
    let gb_norm = norm(&gb);
    let gb_unit: Vec<f64> = gb.iter().map(|g| g / gb_norm).collect();

    // The surrogate's push along ĝ_b, minibatch by minibatch.
    let (minibatch, per_rollout) = trainer.cfg.minibatches(batches[0].2.len());
    let mut rng = rand::rngs::StdRng::seed_from_u64(0);
    let mut pushes = Vec::new();
    let mut gs = vec![0f64; gb.len()];
    for (obs, actions, adv) in &batches {
        let mut idx: Vec<usize> = (0..adv.len()).collect();
        idx.shuffle(&mut rng);
        for mb in idx.chunks(minibatch).take(per_rollout) {
            let b = mb.len();
            let gather = |src: &[f32], w: usize| -> Vec<f32> {
                mb.iter().flat_map(|&i| src[i * w..(i + 1) * w].iter().copied()).collect()
            };
            let obs = Tensor::from_vec(gather(obs, d), (b, d), &Device::Cpu)?;
            let actions = Tensor::from_vec(gather(actions, a), (b, a), &Device::Cpu)?;
            let adv = Tensor::from_vec(gather(adv, 1), b, &Device::Cpu)?;
            let adv = if trainer.cfg.normalize_advantage && trainer.cfg.advantage_norm == AdvantageNorm::Minibatch {
                ppo::normalize(&adv)?
            } else {
                adv
            };
            let mean = trainer.policy.actor.forward(&obs, true)?;
            let log_prob = trainer.policy.log_prob(&mean, &actions)?;
            let (loss, _) = ppo::clipped_surrogate(&log_prob, &log_prob.detach(), &adv, trainer.cfg.clip_range)?;
            let g = flat(&loss.backward()?)?;
            pushes.push(dot(&g, &gb_unit));
            for (acc, g) in gs.iter_mut().zip(&g) {
                *acc += g;
            }
        }
    }
    let k = pushes.len() as f64;
    gs.iter_mut().for_each(|g| *g /= k);
    let push = dot(&gs, &gb_unit);
    let push_sd = (pushes.iter().map(|p| (p - push).powi(2)).sum::<f64>() / (k - 1.0)).sqrt();
    let big_sd = push_sd / (RL_GAMES_MINIBATCH as f64 / minibatch as f64).sqrt();

    excess.sort_by(f32::total_cmp);
    let share = |t: f32| excess.iter().filter(|x| **x > t).count() as f64 / excess.len() as f64;
    println!("{dir}: {n_total} samples from {rollouts} rollouts; minibatches of {minibatch}, {} of them", pushes.len());
    println!(
        "actor mean in units of the bounds: |u| > 1 {:.1} %, > 1.1 {:.1} %, median {:.2}, max {:.2}",
        100.0 * share(1.0),
        100.0 * share(1.1),
        excess[excess.len() / 2],
        excess[excess.len() - 1]
    );
    println!("|g_b| (unweighted bounds loss) = {gb_norm:.4e}; |g_s| (surrogate, all samples) = {:.4e}", norm(&gs));
    println!(
        "push s = <g_s, g_b/|g_b|> over all samples = {push:.4e} ± {:.4e} (standard error; negative: outwards)",
        push_sd / k.sqrt()
    );
    println!("  balancing weight c* = -s/|g_b| = {:.3e} ± {:.3e}", -push / gb_norm, push_sd / k.sqrt() / gb_norm);
    println!(
        "  minibatch noise of s: sd {push_sd:.4e} at {minibatch} -> {:.3e} as a weight; \
         at {RL_GAMES_MINIBATCH} (sd/sqrt({})) {big_sd:.4e} -> {:.3e}",
        push_sd / gb_norm,
        RL_GAMES_MINIBATCH / minibatch,
        big_sd / gb_norm
    );
    for c in [1e-4, 1e-2] {
        println!(
            "  weight {c:e}: pull c*|g_b| = {:.4e}, {:.2}x the push, {:.2}x its sd at {minibatch}, {:.2}x at {RL_GAMES_MINIBATCH}",
            c * gb_norm,
            c * gb_norm / push.abs(),
            c * gb_norm / push_sd,
            c * gb_norm / big_sd
        );
    }
    Ok(())
}

fn dot(x: &[f64], y: &[f64]) -> f64 {
    x.iter().zip(y).map(|(a, b)| a * b).sum()
}

fn norm(x: &[f64]) -> f64 {
    dot(x, x).sqrt()
}
