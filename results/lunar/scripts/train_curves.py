"""Final training-curve figure: mean return of the last 100 training episodes (stochastic
policy) at 400k steps, ours (metrics.csv ep_return_mean at the last iteration) and SB3 on Box2D
(Monitor csv). Usage: python train_curves.py RUNS_DIR SB3_DIR"""
import csv, glob, sys
import numpy as np
runs, sb3 = sys.argv[1:3]
for s in range(3):
    rows = list(csv.DictReader(open(f"{runs}/s{s}/metrics.csv")))
    print(f"ours s{s}: ep_return_mean at {rows[-1]['timesteps']} steps = {float(rows[-1]['ep_return_mean']):.1f}")
for f in sorted(glob.glob(f"{sb3}/sb3_s*.monitor.csv")):
    r = np.array([float(l.split(",")[0]) for l in open(f).read().splitlines()[2:]])
    print(f"{f.rsplit('/', 1)[1]}: {len(r)} episodes, last-100 mean {r[-100:].mean():.1f}")
