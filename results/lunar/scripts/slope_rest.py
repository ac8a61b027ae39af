"""A lander at rest on a slope, then a constant side engine (the scene of
tasks/tests/lunar.rs). Usage: python slope_rest.py DEGREES HEIGHT A1, e.g. 6 0.66 1."""
import sys
import numpy as np
from box2d_common import slope_scene

degrees, height, a1 = (float(x) for x in sys.argv[1:4])
env = slope_scene(degrees, height)
both = 0
spin = 0.0
for k in range(250):
    act = np.array([-1.0, 0.0]) if k < 100 else np.array([-1.0, a1])
    s_, r, term, trunc, _ = env.step(act)
    if k >= 100:
        both += int(s_[6] > 0 and s_[7] > 0)
        spin = max(spin, abs(env.lander.angularVelocity))
    if k % 25 == 24 or term:
        print(k, "x %.3f z %.3f th %.3f vx %.3f w %.3f legs %.3f %.3f c %d%d awake %s r %.2f" % (env.lander.position[0], env.lander.position[1], env.lander.angle, env.lander.linearVelocity[0], env.lander.angularVelocity, env.legs[0].joint.angle, env.legs[1].joint.angle, s_[6], s_[7], env.lander.awake, r))
    if term:
        print("terminated at", k, "reward", r)
        break
print("firing: both legs down", both, "/ 150, max spin", round(spin, 4), "rad/s")
