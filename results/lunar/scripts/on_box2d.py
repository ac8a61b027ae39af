"""Our trained lunar policies on Box2D LunarLanderContinuous-v3: 100 deterministic episodes
each (reset seeds 0..99), with the endings. The numpy actor is transfer.py's (checked there
against the Rust policy to 1.4e-6).
Usage: python on_box2d.py RUN_DIR... (each holding model.safetensors); prints one JSON line a run"""
import json, sys
import numpy as np
sys.path.insert(0, __file__.rsplit("/", 1)[0])
from box2d_common import evaluate, summary
from safetensors.numpy import load_file


def actor(path):
    w = load_file(path)
    W = [w[f"actor.{k}.weight"].astype(np.float32) for k in ("0", "1", "out")]
    b = [w[f"actor.{k}.bias"].astype(np.float32) for k in ("0", "1", "out")]

    def act(obs):
        x = np.asarray(obs, dtype=np.float32)
        x = np.tanh(x @ W[0].T + b[0])
        x = np.tanh(x @ W[1].T + b[1])
        return np.clip(x @ W[2].T + b[2], -1.0, 1.0)
    return act


for run in sys.argv[1:]:
    s = summary(evaluate(actor(f"{run}/model.safetensors")))
    s["run"] = run
    print(json.dumps(s), flush=True)
