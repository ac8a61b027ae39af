"""SB3 PPO with its defaults on Box2D LunarLanderContinuous-v3, then 100 deterministic
evaluation episodes (reset seeds 0..99).
Usage: python sb3_box2d.py SEED OUTDIR"""
import json, sys, time
import torch
import gymnasium as gym
from stable_baselines3 import PPO
from stable_baselines3.common.monitor import Monitor
sys.path.insert(0, __file__.rsplit("/", 1)[0])
from box2d_common import evaluate, summary

torch.set_num_threads(1)
seed, out = int(sys.argv[1]), sys.argv[2]
env = Monitor(gym.make("LunarLanderContinuous-v3"), f"{out}/sb3_s{seed}")  # training curve
model = PPO("MlpPolicy", env, seed=seed, device="cpu", verbose=0)
t0 = time.time()
model.learn(total_timesteps=400_000)
train_s = time.time() - t0
model.save(f"{out}/sb3_s{seed}.zip")
eps = evaluate(lambda o: model.predict(o, deterministic=True)[0])
s = summary(eps)
s.update(seed=seed, train_seconds=train_s, torch=torch.__version__)
json.dump(dict(summary=s, episodes=eps), open(f"{out}/sb3_eval_s{seed}.json", "w"))
print(json.dumps(s))
