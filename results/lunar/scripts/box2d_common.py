"""Shared helpers for results/lunar/box2d_check.md: run deterministic episodes of a policy on
Gymnasium's Box2D LunarLanderContinuous-v3 and classify each episode's ending."""
import numpy as np
import gymnasium as gym
from safetensors.numpy import load_file


def policy(path):
    """The workbench's deterministic 64-64 tanh actor from its model.safetensors, in numpy."""
    w = load_file(path)
    W = [w[f"actor.{k}.weight"] for k in ("0", "1", "out")]
    b = [w[f"actor.{k}.bias"] for k in ("0", "1", "out")]
    return lambda x: np.clip(np.tanh(np.tanh(x @ W[0].T + b[0]) @ W[1].T + b[1]) @ W[2].T + b[2], -1, 1)


def run_episode(env, act, seed):
    """One episode on reset(seed=seed); act(obs) -> action (already clipped to [-1, 1]).
    Returns dict(ret, len, outcome) with outcome in landed / crash / out / timeout."""
    obs, _ = env.reset(seed=seed)
    ret, n = 0.0, 0
    while True:
        obs, r, term, trunc, _ = env.step(act(obs))
        ret += float(r)
        n += 1
        if term or trunc:
            break
    u = env.unwrapped
    if trunc and not term:
        outcome = "timeout"
    elif r == 100:
        outcome = "landed"
    elif u.game_over:
        outcome = "crash"
    else:
        outcome = "out"  # |x| >= 1 (flew off the screen), also -100
    return dict(seed=seed, ret=ret, len=n, outcome=outcome, last_reward=float(r))


def evaluate(act, episodes=100):
    env = gym.make("LunarLanderContinuous-v3")
    return [run_episode(env, act, k) for k in range(episodes)]


def summary(eps):
    r = np.array([e["ret"] for e in eps])
    c = {k: sum(e["outcome"] == k for e in eps) for k in ("landed", "crash", "out", "timeout")}
    return dict(mean=float(r.mean()), sd=float(r.std()), median=float(np.median(r)),
                mean_len=float(np.mean([e["len"] for e in eps])), **c)


def actor_mean(path):
    """Our trained policy's action mean, unclipped, in numpy: the plain tanh MLP 8-64-64-2 of
    model.safetensors (transfer.py checks this port against the Rust policy to 1.4e-6)."""
    from safetensors.numpy import load_file
    w = load_file(path)
    W = [w[f"actor.{k}.weight"].astype(np.float32) for k in ("0", "1", "out")]
    b = [w[f"actor.{k}.bias"].astype(np.float32) for k in ("0", "1", "out")]

    def mean(obs):
        x = np.asarray(obs, dtype=np.float32)
        x = np.tanh(x @ W[0].T + b[0])
        x = np.tanh(x @ W[1].T + b[1])
        return x @ W[2].T + b[2]
    return mean


def actor(path):
    """The deterministic action the workbench takes: [`actor_mean`] clipped to [-1, 1]."""
    mean = actor_mean(path)
    return lambda obs: np.clip(mean(obs), -1.0, 1.0)


def slope_scene(degrees, height, tilt=0.0):
    """Gymnasium's LunarLanderContinuous-v3 with its terrain replaced by a uniform slope through
    (0, 1) and the lander `height` m above the slope at x = 10, turned `tilt` rad, its legs
    brought onto their limits by 2 s of the leg motors without gravity (as they are when a
    falling lander touches down), then gravity restored. The scenes of tasks/tests/lunar.rs and lunar_model.rs."""
    from Box2D.b2 import edgeShape
    env = gym.make("LunarLanderContinuous-v3").unwrapped
    env.reset(seed=0)
    w = env.world
    w.DestroyBody(env.moon)
    slope = np.tan(np.radians(degrees))
    xs = np.arange(0, 21, 2.0)
    ys = 1.0 + xs * slope
    env.moon = w.CreateStaticBody(shapes=edgeShape(vertices=[(0, 0), (20, 0)]))
    for i in range(len(xs) - 1):
        env.moon.CreateEdgeFixture(vertices=[(xs[i], ys[i]), (xs[i + 1], ys[i + 1])], density=0, friction=0.1)
    # A turned lander settles its legs 3 m higher, clear of the slope, and is then lowered.
    lift = 3.0 if tilt else 0.0
    dy = 1.0 + 10 * slope + height + lift - env.lander.position[1]
    for b in [env.lander] + env.legs:
        b.position = (b.position[0] - env.lander.position[0] + 10.0, b.position[1] + dy)
        b.linearVelocity = (0, 0)
        b.angularVelocity = 0
    w.gravity = (0, 0)
    for _ in range(100):
        w.Step(1.0 / 50, 180, 60)
    pivot = np.array(env.lander.position)
    c, s_ = np.cos(tilt), np.sin(tilt)
    for b in [env.lander] + env.legs:
        # Turn the whole lander rigidly about the hull origin (`tilt` rad, counter-clockwise).
        d = np.array(b.position) - pivot
        b.transform = (tuple(pivot - [0, lift] + [c * d[0] - s_ * d[1], s_ * d[0] + c * d[1]]), b.angle + tilt)
        b.linearVelocity = (0, 0)
        b.angularVelocity = 0
    w.gravity = (0, -10)
    for b in [env.lander] + env.legs:
        b.awake = True
    env.game_over = False
    env.prev_shaping = None
    return env
