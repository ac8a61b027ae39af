"""Our trained lunar policies on Box2D LunarLanderContinuous-v3: 100 deterministic episodes
each (reset seeds 0..99), with the endings (box2d_common.actor).
Usage: python on_box2d.py RUN_DIR... (each holding model.safetensors); prints one JSON line a run"""
import json, sys
import numpy as np
sys.path.insert(0, __file__.rsplit("/", 1)[0])
from box2d_common import actor, evaluate, summary


for run in sys.argv[1:]:
    s = summary(evaluate(actor(f"{run}/model.safetensors")))
    s["run"] = run
    print(json.dumps(s), flush=True)
