"""SB3's Box2D-trained policies (sb3_box2d.py) as workbench runs, to evaluate them on our
MuJoCo lander: do policies that land on Box2D land here?
The MLP shapes are the same (8-64-64-2 tanh actor, 64-64 critic, state-independent log std), so
the weights are renamed, not converted.
Usage: python sb3_on_ours.py SB3_ZIP TEMPLATE_RUN OUT_RUN
  TEMPLATE_RUN: any lunar vanilla run dir of ours (its config.toml is copied).
Then: workbench eval OUT_RUN --episodes 100 --json"""
import os, shutil, sys
import numpy as np
from safetensors.numpy import save_file
from stable_baselines3 import PPO

zip_path, template, out = sys.argv[1:4]
sd = PPO.load(zip_path, device="cpu").policy.state_dict()
rename = {
    "actor.0": "mlp_extractor.policy_net.0", "actor.1": "mlp_extractor.policy_net.2",
    "actor.out": "action_net", "critic.0": "mlp_extractor.value_net.0",
    "critic.1": "mlp_extractor.value_net.2", "critic.out": "value_net",
}
tensors = {"log_std": sd["log_std"].numpy().astype(np.float32)}
for ours, theirs in rename.items():
    for p in ("weight", "bias"):
        tensors[f"{ours}.{p}"] = sd[f"{theirs}.{p}"].numpy().astype(np.float32)
os.makedirs(out, exist_ok=True)
shutil.copy(f"{template}/config.toml", f"{out}/config.toml")
save_file(tensors, f"{out}/model.safetensors")
print(f"{out}: {len(tensors)} tensors")
