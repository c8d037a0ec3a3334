#!/usr/bin/env python3
"""Writes steady_circle.toml and steady_circle_asymmetric.toml: a mixed school on a steady turn.

Every robot rolls on a circle about its own instantaneous centre at the common rate OMEGA, its
joint fixed, and the robots' linear momenta sum to zero, so the free platform stays at rest and
each robot is on a steady turn as on a fixed platform (see src/control/lqr.rs). The numbers
below are two_link's geometry (model/two_link.toml: wheels and masses at the link midpoints,
(x, y) the tail wheel, theta the tail link's heading, alpha the joint, v the tail wheel's
forward speed). They are only a start: `shoal run` checks the steady turn from the generated
kernels (the lqr law refuses a start whose rates are off by more than 1e-8) and the tests check
the platform at rest from the trajectory.

For a fixed joint angle alpha the two wheel axles meet at the instantaneous centre, on the tail
axle at distance rho = Hy + Hx cot(alpha) from the tail wheel (H the head wheel in the tail
link's frame), so v = rho OMEGA. A robot's momentum is then OMEGA e_z x m (COM - centre); the
two active robots' headings are chosen so that theirs cancel the passive robot's (a triangle).
Every heading is then turned by -PHASE_ERROR (a rotation of the whole school, still steady), so
that the controller starts PHASE_ERROR behind theta_des = t.

Run: python3 scenarios/mixed/steady_circle.py
"""
import math
import os

OMEGA = 1.0
PHASE_ERROR = 0.01
PASSIVE = dict(mt=1.0, mh=2.0, lt=1.0, lh=2.0, jt=0.25, jh=2.0, alpha=0.5)
ACTIVE = {
    "steady_circle": dict(mt=1.5, mh=1.5, lt=1.5, lh=1.5, jt=1.0, jh=1.0, alpha=0.6),
    "steady_circle_asymmetric": dict(mt=1.0, mh=2.0, lt=1.0, lh=2.0, jt=0.25, jh=2.0, alpha=0.6),
}


def turn(r):
    """rho, and m (COM - centre) in the tail link's frame (heading 0)."""
    a = r["alpha"]
    hx = r["lt"] / 2 + r["lh"] / 2 * math.cos(a)
    hy = r["lh"] / 2 * math.sin(a)
    rho = hy + hx / math.tan(a)
    m = r["mt"] + r["mh"]
    return rho, (r["mh"] * hx, r["mh"] * hy - m * rho)


def rotate(t, v):
    c, s = math.cos(t), math.sin(t)
    return (c * v[0] - s * v[1], s * v[0] + c * v[1])


def robot(r, position, heading, v, joint):
    return f"""[[robots]]
position = [{position[0]!r}, {position[1]!r}]
heading = {heading!r}
head = {{ mass = {r['mh']!r}, length = {r['lh']!r}, inertia = {r['jh']!r} }}
tail = {{ mass = {r['mt']!r}, length = {r['lt']!r}, inertia = {r['jt']!r} }}
{joint}
initial = {{ v = {v!r} }}
"""


def scenario(name, act):
    rho0, s0 = turn(PASSIVE)
    rhoa, sa = turn(act)
    n0, na = math.hypot(*s0), math.hypot(*sa)
    if not n0 <= 2 * na:
        raise SystemExit(f"{name}: the active robots cannot cancel the passive robot's momentum")
    phi = math.acos(n0 / (2 * na))
    towards = math.atan2(-s0[1], -s0[0]) - math.atan2(sa[1], sa[0])
    headings = [0.0, towards + phi, towards - phi]
    # the momenta cancel (to rounding)
    total = [s0[k] + rotate(headings[1], sa)[k] + rotate(headings[2], sa)[k] for k in range(2)]
    assert max(abs(t) for t in total) < 1e-12, total
    headings = [h - PHASE_ERROR for h in headings]
    band = (0.2, 1.0)
    active_joint = (
        f'joint = {{ kind = "actuated", alpha0 = {act["alpha"]!r}, band = [{band[0]}, {band[1]}], rate_max = 2.0 }}'
    )
    passive_joint = (
        f'joint = {{ kind = "spring", stiffness = 0.0, damping = 0.0, alpha0 = {PASSIVE["alpha"]!r}, alphadot0 = 0.0 }}'
    )
    kind = "symmetric" if name == "steady_circle" else "asymmetric"
    return f"""# Mixed school: theta_des = t with two {kind} active robots, from a steady turn.
# Written by steady_circle.py (do not edit; edit and run the script): every robot rolls about
# its own instantaneous centre at 1 rad/s with its joint fixed and the momenta cancelling, so
# the free platform stays at rest; the whole school starts {PHASE_ERROR} rad behind the target.
# The lqr law holds the turn by feeding back the whole reduced state (src/control/lqr.rs).
# From rest the same target is not reachable (circle.toml): bounded joints cannot sustain a
# turn by instantaneous feedback, but they can hold one. See the README's "Mixed schools".
name = "mixed-{name.replace('_', '-')}"
description = "theta_des = t with two {kind} active robots, from a steady turn held by LQR"
duration = 40.0
output_interval = 0.05
rtol = 1e-10
atol = 1e-12

[platform]
kind = "free"
mass = 1.0

# the passive robot: the paper's robot with a free joint
{robot(PASSIVE, (0.0, 0.0), headings[0], rho0 * OMEGA, passive_joint)}
# the active robots, each on its own circle (centres 8 m apart from the passive robot's)
{robot(act, (8.0, 8.0), headings[1], rhoa * OMEGA, active_joint)}
{robot(act, (-8.0, 8.0), headings[2], rhoa * OMEGA, active_joint)}
[controller]
kind = "school"
passive = 0
law = "lqr"
d1 = 4.0
d2 = 4.0
transient = 20.0
target = {{ kind = "ramp", rate = {OMEGA!r}, offset = 0.0 }}
"""


if __name__ == "__main__":
    here = os.path.dirname(os.path.abspath(__file__))
    for name, act in ACTIVE.items():
        with open(os.path.join(here, name + ".toml"), "w") as f:
            f.write(scenario(name, act))
        print("wrote", name + ".toml")
