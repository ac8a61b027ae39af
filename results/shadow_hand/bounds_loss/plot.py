"""Deterministic evaluations of the checkpoints of several runs against training steps, as a
PNG (PIL only): python3 plot.py OUT.png A.jsonl "label A" [B.jsonl "label B" ...]
Each jsonl row is one checkpoint's 20-episode evaluation (eval_snapshots.sh); the steps axis
ends at the last checkpoint of the second file."""
import json
import sys

from PIL import Image, ImageDraw

def load(path):
    return sorted((json.loads(l) for l in open(path)), key=lambda r: r["steps"])

out, args = sys.argv[1], sys.argv[2:]
series = [(load(args[i]), args[i + 1]) for i in range(0, len(args), 2)]
steps_max = max(r["steps"] for r in series[min(1, len(series) - 1)][0])
series = [([r for r in rows if r["steps"] <= steps_max], label) for rows, label in series]
COLOURS, GREY = [(31, 119, 180), (230, 120, 20), (44, 160, 44), (148, 103, 189)], (120, 120, 120)
panels = [("sm", "Sm (paper scale)", 1.82), ("return", "return", None), ("rot_error", "rotation error to the goal, rad", None)]
W, PH, L, R, T, B = 900, 220, 70, 30, 30, 30
H = PH * len(panels) + 24 + 16 * len(series)
img = Image.new("RGB", (W, H), "white")
d = ImageDraw.Draw(img, "RGBA")
x = lambda s: L + (W - L - R) * s / steps_max
for i, (key, label, paper) in enumerate(panels):
    top = T + i * PH
    bottom = top + PH - B - T
    vmax = max(r[key] for rows, _ in series for r in rows) * 1.08
    y = lambda v: bottom - (bottom - top) * v / vmax
    d.line([(L, bottom), (W - R, bottom)], fill="black")
    d.line([(L, top), (L, bottom)], fill="black")
    for k in range(5):
        v = vmax * k / 4
        d.text((8, y(v) - 6), f"{v:,.0f}" if vmax > 100 else f"{v:.2f}", fill="black")
    for k in range(0, int(steps_max / 1e6) + 1):
        d.text((x(k * 1e6) - 8, bottom + 4), f"{k}M", fill="black")
    d.text((L + 8, top - 16), label, fill="black")
    for (rows, _), colour in zip(series, COLOURS):
        d.line([(x(r["steps"]), y(r[key])) for r in rows], fill=colour, width=2)
    if paper is not None:
        for s in range(L, W - R, 12):
            d.line([(s, y(paper)), (s + 6, y(paper))], fill=GREY)
        d.text((W - R - 250, y(paper) - 14), f"paper's Vanilla, 300 M steps: {paper}", fill=GREY)
for k, ((_, label), colour) in enumerate(zip(series, COLOURS)):
    d.text((L, PH * len(panels) + 4 + 16 * k), label, fill=colour)
d.text((L, H - 18), "shadow_hand, goal_rotation z, goal_range 0.25, Vanilla, seed 0; deterministic, 20 episodes per checkpoint", fill=GREY)
img.save(out)
