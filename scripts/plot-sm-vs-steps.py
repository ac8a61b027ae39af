"""Sm and return against training steps, from a snap_eval.jsonl of checkpoint evaluations
(one JSON object per line with steps, sm, sm_sd and return), as a PNG, with PIL only:

    python3 scripts/plot-sm-vs-steps.py SNAP_EVAL.jsonl OUT.png PAPER_SM "PAPER LABEL" "CAPTION"

PAPER_SM is drawn as a dashed line; CAPTION names the run under the x axis."""
import json
import math
import sys

from PIL import Image, ImageDraw


def nice_step(span):
    """The smallest of 1, 2, 5 × 10^k that is at least span."""
    base = 10 ** math.floor(math.log10(span))
    return next(m * base for m in (1, 2, 5, 10) if m * base >= span)


source, target, paper_sm, paper_label, caption = sys.argv[1], sys.argv[2], float(sys.argv[3]), sys.argv[4], sys.argv[5]
rows = sorted((json.loads(line) for line in open(source)), key=lambda r: r["steps"])
W, H, L, R, T, B = 900, 480, 70, 80, 40, 60
BLUE, RED, GREY = (31, 119, 180), (214, 39, 40), (120, 120, 120)
steps_max = max(r["steps"] for r in rows)
sm_max = max(max(r["sm"] + r["sm_sd"] for r in rows), paper_sm) * 1.05
ret_max = max(r["return"] for r in rows) * 1.05
ret_tick = nice_step(ret_max / 5)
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
for k in range(0, int(ret_max / ret_tick) + 1):
    d.text((W - R + 8, y(k * ret_tick, ret_max) - 6), f"{k * ret_tick:g}", fill=RED)
band = [(x(r["steps"]), y(r["sm"] + r["sm_sd"], sm_max)) for r in rows]
band += [(x(r["steps"]), y(max(r["sm"] - r["sm_sd"], 0), sm_max)) for r in reversed(rows)]
d.polygon(band, fill=BLUE + (40,))
for key, top, colour in [("sm", sm_max, BLUE), ("return", ret_max, RED)]:
    d.line([(x(r["steps"]), y(r[key], top)) for r in rows], fill=colour, width=2)
paper = y(paper_sm, sm_max)
for s in range(L, W - R, 12):
    d.line([(s, paper), (s + 6, paper)], fill=BLUE)
d.text((W - R - 230, paper - 16), paper_label, fill=BLUE)
d.text((L, 12), "Sm (paper scale; deterministic, 20 episodes, band = ± sd)", fill=BLUE)
d.text((W - R - 40, 12), "return", fill=RED)
d.text((L + 150, H - 24), caption, fill=GREY)
img.save(target)
