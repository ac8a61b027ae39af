"""A lander at rest on flat ground at y = 1 (the slope_scene at 0°), 30 steps engines off: where
its hull and legs stand on Box2D. Shows Box2D's joint angle against the legs' own angles (the
joint counts from its reference angle, i·0.05) and the gap its skins leave under the legs.
Usage: python legs_rest.py"""
import numpy as np
from box2d_common import slope_scene

env = slope_scene(0.0, 0.66)
for _ in range(30):
    env.step(np.array([-1.0, 0.0]))
print("hull origin (%.4f, %.4f), angle %.4f" % (*env.lander.position, env.lander.angle))
for name, leg in zip(["right", "left"], env.legs):
    lowest = min((leg.transform * v)[1] for v in leg.fixtures[0].shape.vertices)
    print("%s leg: joint angle %.4f, own angle %.4f, reference %.4f, lowest corner %.4f above the terrain, skin %.3f"
          % (name, leg.joint.angle, leg.angle - env.lander.angle, leg.angle - env.lander.angle - leg.joint.angle,
             lowest - 1.0, leg.fixtures[0].shape.radius))
