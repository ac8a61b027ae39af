import sys
import numpy as np, gymnasium as gym, Box2D
from Box2D.b2 import edgeShape, fixtureDef
env = gym.make("LunarLanderContinuous-v3").unwrapped
env.reset(seed=0)
w = env.world
w.DestroyBody(env.moon)
slope = np.tan(np.radians(float(__import__("sys").argv[1])))
xs = np.arange(0, 21, 2.0); ys = 1.0 + xs * slope
env.moon = w.CreateStaticBody(shapes=edgeShape(vertices=[(0, 0), (20, 0)]))
for i in range(len(xs) - 1):
    env.moon.CreateEdgeFixture(vertices=[(xs[i], ys[i]), (xs[i+1], ys[i+1])], density=0, friction=0.1)
# Place the lander (and legs) above x=10, at rest, level.
ground = 1.0 + 10 * slope
dy = ground + float(__import__("sys").argv[2]) - env.lander.position[1]
for b in [env.lander] + env.legs:
    b.position = (b.position[0] - env.lander.position[0] + 10.0, b.position[1] + dy)
    b.linearVelocity = (0, 0); b.angularVelocity = 0
w.gravity = (0, 0)
for _ in range(100):
    env.world.Step(1.0 / 50, 180, 60)
for b in [env.lander] + env.legs:
    b.linearVelocity = (0, 0); b.angularVelocity = 0
print("legs before the drop", env.legs[0].joint.angle, env.legs[1].joint.angle, "pos", env.lander.position)
w.gravity = (0, -10)
for b in [env.lander] + env.legs:
    b.awake = True
env.game_over = False
env.prev_shaping = None
a1 = float(sys.argv[3])
both = 0; spin = 0.0
for k in range(250):
    act = np.array([-1.0, 0.0]) if k < 100 else np.array([-1.0, a1])
    s_, r, term, trunc, _ = env.step(act)
    if k >= 100:
        both += int(s_[6] > 0 and s_[7] > 0); spin = max(spin, abs(env.lander.angularVelocity))
    if k % 25 == 24 or term:
        print(k, "x %.3f z %.3f th %.3f vx %.3f w %.3f legs %.3f %.3f c %d%d awake %s r %.2f" % (env.lander.position[0], env.lander.position[1], env.lander.angle, env.lander.linearVelocity[0], env.lander.angularVelocity, env.legs[0].joint.angle, env.legs[1].joint.angle, s_[6], s_[7], env.lander.awake, r))
    if term:
        print("terminated at", k, "reward", r); break
print('firing: both legs down', both, '/ 150, max spin', round(spin, 4), 'rad/s')
