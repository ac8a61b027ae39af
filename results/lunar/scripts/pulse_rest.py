"""Does one engine pulse restart Box2D's sleep time? A lander dropped level 0.66 m onto flat
ground (slope_scene at 0°), engines off, with one side-engine pulse of a1 at step 30: the step it
falls asleep (+100). Box2D restarts the 0.5 s only when a body's solved velocity passes the
tolerances (an impulse wakes only a sleeping body); this shows whether a pulse does that.
Usage: python pulse_rest.py"""
import numpy as np
from box2d_common import slope_scene

for a1, at in ((0.0, None), (0.55, 30), (0.7, 30), (1.0, 30)):
    env = slope_scene(0.0, 0.66)
    for k in range(200):
        act = [-1.0, a1] if k == at else [-1.0, 0.0]
        _, r, term, _, _ = env.step(np.array(act))
        if term:
            print(f"pulse a1={a1} at step {at}: asleep at step {k}, reward {r}")
            break
