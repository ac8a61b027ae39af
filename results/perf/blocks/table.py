"""Prints run.sh's rounds as a table: seconds per update by round, threads and binary."""
import json, sys
for line in open(sys.argv[1]):
    r = json.loads(line)
    run = r["run"]
    if r["who"] == "pytorch":
        s, extra = run["seconds_per_update"], ""
    else:
        m = run["methods"][0]
        s = m["seconds_per_update"]
        extra = f"fraction {m['fraction_of_peak']:.2f} of peak {run['peak_gflops_learner_threads']:.0f}"
    print(r["round"], r["threads"], f"{r['who']:8}", f"{s:.3f}", "load", r["load"], extra)
