"""After the first both-legs contact: how often both legs stay in contact, the hull tilt and
spin 50 steps later, and how often the side engine fires after it (the same policy on both
simulators; ours from the lunar_actions.rs dumps, Box2D rerun on reset seeds 0..99).
Usage: python settle_diag.py RUNS_DIR RUST_DUMP_DIR"""
import json, sys
import numpy as np
import gymnasium as gym
from box2d_common import policy

runs, dumps = sys.argv[1:3]


def box2d_obs(act, seed, env):
    o, _ = env.reset(seed=seed)
    obs = [o]
    while True:
        o, r, term, trunc, _ = env.step(act(o))
        obs.append(o)
        if term or trunc:
            return np.array(obs)


def settle(obs, act):
    both = (obs[:, 6] > 0) & (obs[:, 7] > 0)
    if not both.any():
        return None
    k = int(np.argmax(both))
    post = obs[k:]
    a = act(post[:-1]) if len(post) > 1 else np.zeros((0, 2))
    j = min(k + 50, len(obs) - 1)
    return dict(both_frac=float(both[k:].mean()), th50=abs(float(obs[j, 4])), w50=abs(float(obs[j, 5] * 2.5)),
                side_on=float(np.mean(np.abs(a[:, 1]) > 0.5)) if len(a) else np.nan,
                main_on=float(np.mean(a[:, 0] > 0)) if len(a) else np.nan, steps=len(post) - 1)


env = gym.make("LunarLanderContinuous-v3")
for s in range(2):
    act = policy(f"{runs}/s{s}/model.safetensors")
    d = json.load(open(f"{dumps}/rust_s{s}.json"))
    for name, trajs in (("ours ", [np.array(o) for o in d["all_obs"]]),
                        ("box2d", [box2d_obs(act, k, env) for k in range(100)])):
        st = [x for x in (settle(o, act) for o in trajs) if x]
        f = lambda k: np.nanmean([x[k] for x in st])
        print(f"s{s} {name}: n={len(st)} both-legs-in-contact after first both-contact {f('both_frac'):.2f}; "
              f"|th| 50 steps later {f('th50'):.3f} (median {np.median([x['th50'] for x in st]):.3f}); |w| {f('w50'):.3f} rad/s; "
              f"side engine on {f('side_on'):.2f}, main on {f('main_on'):.2f} of the steps after; median steps after {np.median([x['steps'] for x in st]):.0f}")
