#!/usr/bin/env python3
"""The PPO update of `workbench perf --update-cost --task velocity`, in PyTorch (CPU, f32).

rsl_rl's shapes and loop (rsl_rl/algorithms/ppo.py, legged_gym's LeggedRobotCfgPPO): ELU
[512, 256, 128] actor and critic, observation 48, 12 actions, a state-independent std; 3072
samples (128 envs x 24 steps), 5 epochs x 4 minibatches; per minibatch the adaptive-KL learning
rate, the clipped surrogate, the clipped value loss and the entropy bonus, Adam after a global
gradient-norm clip. The rollout is random data of the right shapes: the cost of an update does
not depend on its values.

Prints JSON: seconds per update (median of --updates after one warm-up) and rollout samples
consumed per second of update, on --threads threads.
"""
import argparse
import json
import statistics
import time

import torch
from torch import nn

OBS, ACT, HIDDEN = 48, 12, (512, 256, 128)
ENVS, STEPS, EPOCHS, MINIBATCHES = 128, 24, 5, 4
CLIP, VALUE_COEF, ENTROPY_COEF, MAX_GRAD_NORM = 0.2, 1.0, 0.01, 1.0
LR, DESIRED_KL = 1e-3, 0.01


def mlp(out):
    layers, prev = [], OBS
    for h in HIDDEN:
        layers += [nn.Linear(prev, h), nn.ELU()]
        prev = h
    return nn.Sequential(*layers, nn.Linear(prev, out))


class ActorCritic(nn.Module):
    def __init__(self):
        super().__init__()
        self.actor, self.critic = mlp(ACT), mlp(1)
        self.std = nn.Parameter(torch.ones(ACT))


def update(ac, opt, ro, lr):
    n = ro["obs"].shape[0]
    size = n // MINIBATCHES
    for _ in range(EPOCHS):
        perm = torch.randperm(n)
        for k in range(MINIBATCHES):
            idx = perm[k * size:(k + 1) * size]
            obs, actions = ro["obs"][idx], ro["actions"][idx]
            old_logp, adv, ret = ro["logp"][idx], ro["adv"][idx], ro["ret"][idx]
            old_mu, old_sigma, old_v = ro["mu"][idx], ro["sigma"][idx], ro["values"][idx]
            mu = ac.actor(obs)
            dist = torch.distributions.Normal(mu, ac.std.expand_as(mu))
            logp = dist.log_prob(actions).sum(-1)
            value = ac.critic(obs).squeeze(-1)
            entropy = dist.entropy().sum(-1)
            with torch.inference_mode():
                sigma = ac.std.expand_as(mu)
                kl = torch.sum(torch.log(sigma / old_sigma + 1e-5)
                               + (old_sigma.square() + (old_mu - mu).square()) / (2.0 * sigma.square()) - 0.5, -1).mean()
                if kl > DESIRED_KL * 2.0:
                    lr = max(1e-5, lr / 1.5)
                elif 0.0 < kl < DESIRED_KL / 2.0:
                    lr = min(1e-2, lr * 1.5)
                for g in opt.param_groups:
                    g["lr"] = lr
            ratio = torch.exp(logp - old_logp)
            surrogate = torch.max(-adv * ratio, -adv * torch.clamp(ratio, 1 - CLIP, 1 + CLIP)).mean()
            v_clipped = old_v + (value - old_v).clamp(-CLIP, CLIP)
            value_loss = torch.max((value - ret).square(), (v_clipped - ret).square()).mean()
            loss = surrogate + VALUE_COEF * value_loss - ENTROPY_COEF * entropy.mean()
            opt.zero_grad()
            loss.backward()
            nn.utils.clip_grad_norm_(ac.parameters(), MAX_GRAD_NORM)
            opt.step()
    return lr


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--threads", type=int, default=1, help="torch.set_num_threads (default 1)")
    p.add_argument("--updates", type=int, default=10, help="timed updates after one warm-up (default 10)")
    a = p.parse_args()
    if a.threads < 1 or a.updates < 1:
        p.error("--threads and --updates must be at least 1")
    torch.set_num_threads(a.threads)
    torch.manual_seed(0)
    ac = ActorCritic()
    opt = torch.optim.Adam(ac.parameters(), lr=LR, eps=1e-5)
    n = ENVS * STEPS
    with torch.no_grad():
        obs = torch.randn(n, OBS)
        mu = ac.actor(obs)
        actions = mu + torch.randn(n, ACT)
        ro = {
            "obs": obs, "actions": actions, "mu": mu, "sigma": torch.ones(n, ACT),
            "logp": torch.distributions.Normal(mu, 1.0).log_prob(actions).sum(-1),
            "values": ac.critic(obs).squeeze(-1), "adv": torch.randn(n), "ret": torch.randn(n),
        }
    lr = update(ac, opt, ro, LR)  # warm-up
    times = []
    for _ in range(a.updates):
        t0 = time.perf_counter()
        lr = update(ac, opt, ro, lr)
        times.append(time.perf_counter() - t0)
    s = statistics.median(times)
    print(json.dumps({"peer": "pytorch", "torch": torch.__version__, "threads": a.threads,
                      "samples_per_update": n, "seconds_per_update": s, "samples_per_s": n / s}))


if __name__ == "__main__":
    main()
