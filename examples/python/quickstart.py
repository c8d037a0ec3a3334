"""shoal from Python: a quickstart.

Run from the repository root, after `pip install` of the wheel (see the README):

    python examples/python/quickstart.py [OUT_DIR]

1. runs a paper scenario (two robots on a free platform) and reads its result as numpy arrays;
2. calls a generated kernel over an array of states;
3. runs the help-or-hinder sweep (robot 1's gait phase against its heading; how far robot 0
   travels relative to the platform in 8 gait cycles) and draws it with matplotlib.
"""

import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

import shoal

root = Path(__file__).resolve().parents[2]
out = Path(sys.argv[1]) if len(sys.argv) > 1 else Path("results/python")
out.mkdir(parents=True, exist_ok=True)

# 1. one run
school = shoal.Scenario.from_toml(root / "scenarios/paper/school_of_two.toml")
res = shoal.run(school)
print(res, "platform moved to", res.final["platform_x"], res.final["platform_y"])
print("momentum conserved to", res.diagnostics["max_momentum_error"], "kg m/s")

# the same scenario with robot 1 a quarter cycle later
later = shoal.run(school.with_values({"robots.1.joint.phase": np.pi / 2}))
print("with robot 1 a quarter cycle later:", later.final["platform_x"])

# 2. a kernel over arrays: the passive robot's forward acceleration against its joint angle
k = shoal.kernels.two_link.regular_spring
alpha = np.linspace(-1.2, 1.2, 241)
acc = k(x=0, y=0, theta=0, alpha=alpha, alphadot=0.5, v=1.0, Xddot=0, Xdot=0, Yddot=0, Ydot=0)
print(f"{k}: vdot from {acc['vdot'].min():.3f} to {acc['vdot'].max():.3f} m/s^2")

# 3. the help-or-hinder sweep, as `shoal sweep scenarios/sweeps/help_or_hinder.toml` runs it
sw = shoal.sweep(root / "scenarios/sweeps/help_or_hinder.toml")
n_phase, n_heading = sw["shape"]
phase = sw["robots.1.joint.phase"].reshape(n_phase, n_heading)
heading = sw["robots.1.heading"].reshape(n_phase, n_heading)
disp = sw["r0_displacement"].reshape(n_phase, n_heading)
assert all(s == "ok" for s in sw["status"]), "every point ran"

fig, ax = plt.subplots(figsize=(7, 5))
mesh = ax.pcolormesh(phase, heading, disp, shading="nearest", cmap="viridis")
fig.colorbar(mesh, ax=ax, label="robot 0 displacement relative to the platform [m]")
ax.set_xlabel("robot 1 gait phase [rad]")
ax.set_ylabel("robot 1 heading [rad]")
ax.set_title("help or hinder: robot 1's effect on robot 0 (8 gait cycles)")
fig.tight_layout()
fig.savefig(out / "help_or_hinder.png", dpi=120)
best = np.unravel_index(np.argmax(disp), disp.shape)
print(
    f"{disp.size} runs; robot 0 goes furthest ({disp[best]:.2f} m) at phase "
    f"{phase[best]:.3f} rad, heading {heading[best]:.3f} rad; wrote {out / 'help_or_hinder.png'}"
)
