"""A hard landing on a slope, engines off (the scene of tasks/tests/lunar_model.rs).
Usage: python slope_drop.py DEGREES HEIGHT, e.g. 15 1.2."""
import sys
import numpy as np
from box2d_common import slope_scene

degrees, height = (float(x) for x in sys.argv[1:3])
env = slope_scene(degrees, height)
worst = [0, 0]
touched = False
for k in range(150):
    env.world.Step(1.0 / 50, 180, 60)
    a = [env.legs[0].joint.angle, env.legs[1].joint.angle]
    worst = [max(worst[0], a[0] - 0.4), max(worst[1], -0.4 - a[1])]
    touched |= env.game_over
print("after 3 s: pos", np.round(env.lander.position, 3), "angle", round(env.lander.angle, 3))
print("legs off limits by at most", worst, "hull touched", touched)
