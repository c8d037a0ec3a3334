#!/usr/bin/env python3
"""docs/mixed_steady_circle.png: the steady turn held by the lqr law, from three phase errors.

Runs scenarios/mixed/steady_circle.toml with the target's offset at -0.01, 0 and 0.01 (the
school starts at heading -0.01, so e0 = 0, 0.01, 0.02 rad) and plots the passive heading error
and one active joint. Needs matplotlib and a built binary:
    cargo build --release && python3 docs/figures/mixed_steady_circle.py
"""
import csv
import os
import subprocess
import tempfile

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
BIN = os.environ.get("SHOAL_BIN", os.path.join(ROOT, "target", "release", "shoal"))
SRC = open(os.path.join(ROOT, "scenarios", "mixed", "steady_circle.toml")).read()

fig, ax = plt.subplots(1, 2, figsize=(11, 3.8))
with tempfile.TemporaryDirectory() as tmp:
    for off, lab in [(-0.01, "e0 = 0 (on the target)"), (0.0, "e0 = 0.01 rad"), (0.01, "e0 = 0.02 rad")]:
        path = os.path.join(tmp, f"sc{off}.toml")
        text = SRC.replace("rate = 1.0, offset = 0.0 }", f"rate = 1.0, offset = {off} }}")
        assert text != SRC or off == 0.0
        open(path, "w").write(text)
        out = os.path.join(tmp, f"out{off}")
        subprocess.run([BIN, "run", path, "--out", out], check=True, capture_output=True)
        r = list(csv.DictReader(open(os.path.join(out, "trajectory.csv"))))
        t = [float(x["t"]) for x in r]
        e = [abs(float(x["r0_theta"]) - (off + float(x["t"]))) + 1e-16 for x in r]
        ax[0].semilogy(t, e, label=lab)
        ax[1].plot(t, [float(x["r1_alpha"]) for x in r], label=f"r1 alpha, {lab}")
ax[0].set_xlabel("t [s]")
ax[0].set_ylabel("|theta - theta_des| [rad]")
ax[0].legend()
ax[0].grid(True, which="both", alpha=0.3)
ax[0].set_title("passive heading error, theta_des = t")
ax[1].set_xlabel("t [s]")
ax[1].set_ylabel("active joint 1 [rad] (band [0.2, 1.0])")
ax[1].grid(True, alpha=0.3)
ax[1].legend(fontsize=8)
ax[1].set_title("an active joint")
fig.suptitle('scenarios/mixed/steady_circle.toml (law = "lqr"), target offset -0.01 / 0 / 0.01')
fig.tight_layout()
fig.savefig(os.path.join(ROOT, "docs", "mixed_steady_circle.png"), dpi=90)
print("wrote docs/mixed_steady_circle.png")
