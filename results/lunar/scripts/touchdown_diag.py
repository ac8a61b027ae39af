"""Where do the two simulators differ for the same policy? Per episode: the state at first leg
contact (touchdown), whether both legs ever touched, steps from touchdown to the ending, and the
ending; for our env from the obs trajectories dumped by lunar_actions.rs, for Box2D by rerunning
the numpy port (reset seeds 0..99).
Usage: python touchdown_diag.py RUNS_DIR RUST_DUMP_DIR OUTDIR"""
import json, sys
import numpy as np
import gymnasium as gym
from box2d_common import policy

runs, dumps, out = sys.argv[1:4]
# obs scale factors: vx*(W/2)/FPS = 0.2*vx... obs[2] = vx*10/50 -> vx = obs[2]*5; obs[3] = vy*6.667/50 -> vy = obs[3]*7.5
VX, VY, W_ = 5.0, 7.5, 1 / 0.4  # angular: obs[5] = 20*w/50 -> w = obs[5]*2.5


def box2d_traj(act, seed, env):
    o, _ = env.reset(seed=seed)
    obs, acts = [o], []
    while True:
        a = act(o)
        o, r, term, trunc, _ = env.step(a)
        obs.append(o); acts.append(a)
        if term or trunc:
            break
    u = env.unwrapped
    oc = "timeout" if not term else ("landed" if r == 100 else ("crash" if u.game_over else "out"))
    return np.array(obs), np.array(acts), oc


def stats(obs, acts, outcome):
    contact = (obs[:, 6] > 0) | (obs[:, 7] > 0)
    both = (obs[:, 6] > 0) & (obs[:, 7] > 0)
    d = dict(outcome=outcome, len=len(obs) - 1, touched=bool(contact.any()), both=bool(both.any()))
    if contact.any():
        k = int(np.argmax(contact))
        p = obs[k - 1]  # the state of the step before first contact (what lands)
        d.update(td_step=k, td_vy=float(p[3] * VY), td_vx=float(p[2] * VX), td_th=float(p[4]),
                 td_w=float(p[5] * W_), td_x=float(p[0] * 10), after_td=len(obs) - 1 - k,
                 flicker=int(np.sum(np.diff(contact[k:].astype(int)) == -1)))
    f = obs[-1]
    d.update(final_th=float(f[4]), final_x=float(f[0] * 10), final_legs=int(f[6] + f[7]))
    if acts is not None and len(acts):
        tail = acts[-100:]
        d.update(tail_side_on=float(np.mean(np.abs(tail[:, 1]) > 0.5)), tail_main_on=float(np.mean(tail[:, 0] > 0)))
    return d


def table(rows, label):
    def m(key, sel):
        v = [r[key] for r in rows if sel(r) and key in r]
        return f"{np.mean(v):.2f}" if v else "-"
    t = [r for r in rows if r["touched"]]
    oc = {k: sum(r["outcome"] == k for r in rows) for k in ("landed", "crash", "out", "timeout")}
    print(f"{label}: {oc} touched {len(t)} both-legs {sum(r['both'] for r in rows)} "
          f"td_vy {m('td_vy', lambda r: r['touched'])} |td_vx| {np.mean([abs(r['td_vx']) for r in t]) if t else 0:.2f} "
          f"|td_th| {np.mean([abs(r['td_th']) for r in t]) if t else 0:.3f} |td_w| {np.mean([abs(r['td_w']) for r in t]) if t else 0:.2f} "
          f"flicker {m('flicker', lambda r: r['touched'])}")
    for oc_ in ("landed", "crash", "timeout"):
        s = [r for r in t if r["outcome"] == oc_]
        if s:
            print(f"   {oc_:8s} n={len(s):3d} td_vy {np.mean([r['td_vy'] for r in s]):6.2f} |td_vx| {np.mean([abs(r['td_vx']) for r in s]):.2f}"
                  f" |td_th| {np.mean([abs(r['td_th']) for r in s]):.3f} steps touchdown->end {np.median([r['after_td'] for r in s]):.0f}"
                  f" both-legs {sum(r['both'] for r in s)} final |th| {np.mean([abs(r['final_th']) for r in s]):.3f}"
                  f" tail side-on {np.mean([r.get('tail_side_on', np.nan) for r in s]):.2f}")


env = gym.make("LunarLanderContinuous-v3")
res = {}
for s in range(3):
    act = policy(f"{runs}/s{s}/model.safetensors")
    d = json.load(open(f"{dumps}/rust_s{s}.json"))
    ours = []
    for e, o in zip(d["episodes"], d["all_obs"]):
        o = np.array(o)
        acts = act(o[:-1])
        oc = "timeout" if e["len"] >= 1000 else ("landed" if e["last_reward"] == 100 else ("crash" if e["crashed"] else "out"))
        ours.append(stats(o, acts, oc))
    box = [stats(*box2d_traj(act, k, env)) for k in range(100)]
    res[s] = dict(ours=ours, box2d=box)
    table(ours, f"s{s} ours ")
    table(box, f"s{s} box2d")
json.dump(res, open(f"{out}/touchdown_diag.json", "w"))
