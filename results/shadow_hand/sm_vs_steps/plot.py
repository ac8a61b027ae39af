"""Sm and return against training steps, from snap_eval.jsonl, as a PNG (PIL only):
python3 plot.py snap_eval.jsonl sm_vs_steps.png"""
import json
import sys

from PIL import Image, ImageDraw

rows = sorted((json.loads(l) for l in open(sys.argv[1])), key=lambda r: r["steps"])
W, H, L, R, T, B = 900, 480, 70, 80, 40, 60
BLUE, RED, GREY = (31, 119, 180), (214, 39, 40), (120, 120, 120)
steps_max = max(r["steps"] for r in rows)
sm_max = max(r["sm"] + r["sm_sd"] for r in rows) * 1.05
ret_max = max(r["return"] for r in rows) * 1.05
x = lambda s: L + (W - L - R) * s / steps_max
y = lambda v, top: T + (H - T - B) * (1 - v / top)

img = Image.new("RGB", (W, H), "white")
d = ImageDraw.Draw(img, "RGBA")
d.line([(L, H - B), (W - R, H - B)], fill="black")
d.line([(L, T), (L, H - B)], fill=BLUE)
d.line([(W - R, T), (W - R, H - B)], fill=RED)
for k in range(0, int(steps_max / 1e6) + 1):
    d.text((x(k * 1e6) - 8, H - B + 8), f"{k}M", fill="black")
for k in range(0, int(sm_max) + 1):
    d.text((L - 20, y(k, sm_max) - 6), str(k), fill=BLUE)
for k in range(0, int(ret_max / 2000) + 1):
    d.text((W - R + 8, y(k * 2000, ret_max) - 6), str(k * 2000), fill=RED)
band = [(x(r["steps"]), y(r["sm"] + r["sm_sd"], sm_max)) for r in rows]
band += [(x(r["steps"]), y(max(r["sm"] - r["sm_sd"], 0), sm_max)) for r in reversed(rows)]
d.polygon(band, fill=BLUE + (40,))
for key, top, colour in [("sm", sm_max, BLUE), ("return", ret_max, RED)]:
    d.line([(x(r["steps"]), y(r[key], top)) for r in rows], fill=colour, width=2)
paper = y(1.82, sm_max)
for s in range(L, W - R, 12):
    d.line([(s, paper), (s + 6, paper)], fill=BLUE)
d.text((W - R - 230, paper - 16), "paper's Vanilla Sm 1.82 (300 M steps)", fill=BLUE)
d.text((L, 12), "Sm (paper scale; deterministic, 20 episodes, band = ± sd)", fill=BLUE)
d.text((W - R - 40, 12), "return", fill=RED)
d.text((L + 150, H - 24), "training steps: shadow_hand, goal_rotation z, goal_range 0.25, Vanilla, seed 0", fill=GREY)
img.save(sys.argv[2])
