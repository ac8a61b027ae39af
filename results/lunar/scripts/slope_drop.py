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
worst = [0, 0]; touched = False; env.game_over = False
for k in range(150):
    env.world.Step(1.0 / 50, 180, 60)
    a = [env.legs[0].joint.angle, env.legs[1].joint.angle]
    worst[0] = max(worst[0], a[0] - 0.4); worst[1] = max(worst[1], -0.4 - a[1])
    touched |= env.game_over
    if k == 149:
        print(k, "pos", np.round(env.lander.position, 3), "angle", round(env.lander.angle, 3), "legs", np.round(a, 3), "awake", env.lander.awake, "contacts", env.legs[0].ground_contact, env.legs[1].ground_contact)
print("legs off limits by at most", worst, "hull touched", touched)
