"""Sm and return against steps for section 1a, drawn by the shared scripts/plot-sm-vs-steps.py:
python3 plot.py snap_eval.jsonl sm_vs_steps.png"""
import pathlib
import subprocess
import sys

script = pathlib.Path(__file__).resolve().parents[3] / "scripts" / "plot-sm-vs-steps.py"
subprocess.run(
    [sys.executable, str(script), sys.argv[1], sys.argv[2], "1.82", "paper's Vanilla Sm 1.82 (300 M steps)",
     "training steps: shadow_hand, goal_rotation z, goal_range 0.25, Vanilla, seed 0"],
    check=True,
)
