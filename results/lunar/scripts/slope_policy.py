"""One of our trained policies flying a lander set down on a uniform slope, on Box2D: the state
and action every 25 steps, and the ending. The lander starts `height` m above the slope at
x = 10, turned to the slope's angle, so that both legs meet it together.
Usage: python slope_policy.py DEGREES HEIGHT RUN_DIR, e.g. 11.5 0.7 sweeps/cells/lunar/vanilla/s0
  RUN_DIR "side" flies a constant full side engine instead, a = (-1, +1)."""
import sys
import numpy as np
from box2d_common import actor, slope_scene

degrees, height, run = float(sys.argv[1]), float(sys.argv[2]), sys.argv[3]
act = (lambda s: np.array([-1.0, 1.0])) if run == "side" else actor(f"{run}/model.safetensors")
env = slope_scene(degrees, height, tilt=np.radians(degrees))
s, _, _, _, _ = env.step(np.array([-1.0, 0.0]))
x0 = env.lander.position[0]
for k in range(1000):
    a = act(s)
    s, r, term, trunc, _ = env.step(a)
    if k % 25 == 0 or term:
        print("%3d x %+.3f th %.3f vx %+.3f legs %d%d a %+.2f %+.2f r %+.2f awake %s"
              % (k, env.lander.position[0] - x0, env.lander.angle, env.lander.linearVelocity[0],
                 s[6], s[7], a[0], a[1], r, env.lander.awake))
    if term:
        print("ended at step", k, "reward", r)
        break
