"""Print the ground phase of the first two off-pad crashes in our env and the first two off-pad
landings on Box2D of policy s1 (every 6th step from touchdown).
Usage: python offpad_examples.py RUNS_DIR RUST_DUMP_DIR (touchdown_diag.json in RUST_DUMP_DIR)"""
import json, sys
import numpy as np
import gymnasium as gym
from box2d_common import policy
runs, dumps = sys.argv[1:3]


act = policy(f"{runs}/s1/model.safetensors")
d = json.load(open(f"{dumps}/rust_s1.json"))
td = json.load(open(f"{dumps}/touchdown_diag.json"))["1"]


def show(o, title):
    c = (o[:, 6] > 0) | (o[:, 7] > 0)
    k = int(np.argmax(c))
    a = act(o)
    print(title, "touchdown step", k)
    for j in list(range(max(0, k - 2), len(o), 6))[:16]:
        print(f"  t{j-k:+4d} x {o[j,0]*10:6.2f} y {o[j,1]:6.3f} vx {o[j,2]*5:6.2f} vy {o[j,3]*7.5:6.2f} th {o[j,4]:6.3f}"
              f" w {o[j,5]*2.5:6.2f} legs {int(o[j,6])}{int(o[j,7])} a {a[j,0]:5.2f} {a[j,1]:5.2f}")


n = 0
for k, (e, o, t) in enumerate(zip(d["episodes"], d["all_obs"], td["ours"])):
    if t["outcome"] == "crash" and t["touched"] and abs(t["td_x"]) > 2 and n < 2:
        show(np.array(o), f"OURS eval episode {k} crash"); n += 1
env = gym.make("LunarLanderContinuous-v3")
n = 0
for k, t in enumerate(td["box2d"]):
    if t["outcome"] == "landed" and abs(t["td_x"]) > 2 and n < 2:
        ob, _ = env.reset(seed=k)
        obs = [ob]
        while True:
            ob, r, te, tr, _ = env.step(act(ob))
            obs.append(ob)
            if te or tr:
                break
        show(np.array(obs), f"BOX2D seed {k} landed"); n += 1
