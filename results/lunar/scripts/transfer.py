"""Policy transfer: our trained lunar policies (model.safetensors, plain tanh MLP 8-64-64-2)
ported to numpy, checked against the Rust policy means dumped by
workbench/examples/lunar_actions.rs, then evaluated on Box2D LunarLanderContinuous-v3 over
100 deterministic episodes (reset seeds 0..99).
Usage: python transfer.py RUNS_DIR RUST_DUMP_DIR OUTDIR"""
import json, sys
import numpy as np
from safetensors.numpy import load_file
sys.path.insert(0, __file__.rsplit("/", 1)[0])
from box2d_common import actor_mean, evaluate, summary

runs, dumps, out = sys.argv[1:4]


report = {}
for s in range(3):
    path = f"{runs}/s{s}/model.safetensors"
    mean, keys = actor_mean(path), sorted(load_file(path).keys())
    d = json.load(open(f"{dumps}/rust_s{s}.json"))
    fx = np.abs(mean(np.array(d["fixed_obs"])) - np.array(d["fixed_mean"])).max()
    tr = max(np.abs(mean(np.array(t["obs"])) - np.array(t["mean"])).max() for t in d["trajectories"])
    n_tr = sum(len(t["obs"]) for t in d["trajectories"])
    ours = d["episodes"]
    ours_out = {k: 0 for k in ("landed", "crash", "timeout", "other")}
    for e in ours:
        if e["len"] >= 1000:
            ours_out["timeout"] += 1
        elif e["last_reward"] == 100:
            ours_out["landed"] += 1
        elif e["last_reward"] == -100:
            ours_out["crash"] += 1   # hull contact or |x| >= 1
        else:
            ours_out["other"] += 1
    r_ours = np.array([e["ret"] for e in ours])
    eval_json = json.load(open(f"{runs}/s{s}/eval.json"))
    assert np.allclose(r_ours, eval_json["returns"]), "dump does not reproduce eval.json"
    eps = evaluate(lambda o: np.clip(mean(o), -1.0, 1.0))
    sb = summary(eps)
    report[s] = dict(
        keys=keys, port_max_abs_diff_fixed=float(fx), port_max_abs_diff_traj=float(tr), traj_steps=n_tr,
        replay_max_abs_ret_diff=float(max(abs(e["ret"] - e["replay_ret"]) for e in ours)),
        ours=dict(mean=float(r_ours.mean()), sd=float(r_ours.std()), median=float(np.median(r_ours)),
                  mean_len=float(np.mean([e["len"] for e in ours])), **ours_out),
        box2d=sb)
    json.dump(dict(summary=report[s], episodes=eps), open(f"{out}/transfer_s{s}.json", "w"))
    print(s, json.dumps(report[s]))
