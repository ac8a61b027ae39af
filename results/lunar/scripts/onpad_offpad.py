"""Endings split by where the lander first touched down: on the pad (|x| <= 2 m, flat) or off
it (sloped terrain), from touchdown_diag.json. Usage: python onpad_offpad.py touchdown_diag.json"""
import json, sys
import numpy as np
d = json.load(open(sys.argv[1]))
print("| policy | simulator | where | n | landed | crash | timeout | median |th| at end |")
print("|---|---|---|---|---|---|---|---|")
for s in ("0", "1"):
    for sim in ("ours", "box2d"):
        rows = [x for x in d[s][sim] if x["touched"]]
        for where, sel in (("on pad", lambda x: abs(x["td_x"]) <= 2), ("off pad", lambda x: abs(x["td_x"]) > 2)):
            r = [x for x in rows if sel(x)]
            c = {k: sum(x["outcome"] == k for x in r) for k in ("landed", "crash", "timeout")}
            th = np.median([abs(x["final_th"]) for x in r]) if r else float("nan")
            print(f"| s{s} | {sim} | {where} | {len(r)} | {c['landed']} | {c['crash']} | {c['timeout']} | {th:.3f} |")
