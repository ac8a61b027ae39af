"""Our env's time-outs after a touchdown: over the last 200 steps, how often both leg flags are
set, the hull tilt, speed, and whether the side engine would still fire with the flags forced
to (1, 1) (is the flicker what keeps it on?). Also: time-outs that never touched down (hovering).
Usage: python rest_diag.py RUNS_DIR RUST_DUMP_DIR"""
import json, sys
import numpy as np
from box2d_common import policy
runs, dumps = sys.argv[1:3]


for s in range(3):
    act = policy(f"{runs}/s{s}/model.safetensors")
    d = json.load(open(f"{dumps}/rust_s{s}.json"))
    hover, rest = 0, []
    for e, o in zip(d["episodes"], d["all_obs"]):
        if e["len"] < 1000:
            continue
        o = np.array(o)[:-1]
        if not ((o[:, 6] > 0) | (o[:, 7] > 0)).any():
            hover += 1
            continue
        t = o[-200:]
        a = act(t)
        f = t.copy(); f[:, 6:] = 1.0
        af = act(f)
        rest.append(dict(both=np.mean((t[:, 6] > 0) & (t[:, 7] > 0)), th=np.median(np.abs(t[:, 4])),
                         speed=np.median(np.hypot(t[:, 2] * 5, t[:, 3] * 7.5)), x=np.median(np.abs(t[:, 0] * 10)),
                         side=np.mean(np.abs(a[:, 1]) > 0.5), side_forced=np.mean(np.abs(af[:, 1]) > 0.5),
                         main=np.mean(a[:, 0] > 0)))
    print(f"s{s}: time-outs {hover + len(rest)}: never touched down (hovering) {hover}, after touchdown {len(rest)}")
    for r in rest:
        print("   " + " ".join(f"{k} {v:.2f}" for k, v in r.items()))
