#!/usr/bin/env python3
"""Dev tool: write tasks/tests/data/butterworth.json, scipy's Butterworth designs and their
outputs, which tasks/tests/action_filter.rs checks our filter against (within 1e-9).

    python3 -m venv /tmp/fvenv && /tmp/fvenv/bin/pip install scipy numpy
    /tmp/fvenv/bin/python scripts/make_filter_fixtures.py

Each case: butter(order, cutoff_hz, fs=control rate) as (b, a), an input of steps, a chirp and
noise, and lfilter's output started at the steady state of the first input
(zi = lfilter_zi(b, a) * x[0]), as the workbench starts each episode.
"""
import json
import os

import numpy as np
import scipy
from scipy import signal

CASES = [  # (order, cutoff Hz, control rate Hz): Peng's default at 30 Hz and 50 Hz, and others
    (2, 4.0, 30.0),
    (2, 4.0, 50.0),
    (1, 2.0, 20.0),
    (3, 1.5, 20.0),
    (4, 10.0, 100.0),
    (6, 0.5, 10.0),
]

rng = np.random.default_rng(0)
cases = []
for order, cutoff, rate in CASES:
    b, a = signal.butter(order, cutoff, fs=rate)
    t = np.arange(200) / rate
    x = np.where(t > 1.0, 0.8, -0.3) + 0.4 * np.sin(2 * np.pi * (0.2 + 2.0 * t) * t) + 0.2 * rng.standard_normal(t.size)
    y, _ = signal.lfilter(b, a, x, zi=signal.lfilter_zi(b, a) * x[0])
    cases.append({"order": order, "cutoff_hz": cutoff, "rate_hz": rate, "b": b.tolist(), "a": a.tolist(),
                  "x": x.tolist(), "y": y.tolist()})

out = os.path.join(os.path.dirname(__file__), "..", "tasks", "tests", "data", "butterworth.json")
with open(out, "w") as f:
    json.dump({"scipy": scipy.__version__, "cases": cases}, f, indent=1)
print(f"wrote {len(cases)} cases to {os.path.normpath(out)} (scipy {scipy.__version__})")
