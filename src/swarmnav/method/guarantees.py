"""What the theorems guarantee, and how a run judges it (section "What is guaranteed").

The guarantees in report order, their rules, the row of each per-follower monitor, and the one
tolerance above which a bound counts as broken. The engine monitors every guarantee at every
step; the reference engine writes its own copy of the tolerance, so that tests of one against
the other can see an error here.
"""

from __future__ import annotations

GUARANTEES = ("distance", "speed", "acceleration", "connectivity")
"""Every guarantee, in the order of the report."""

RULES = {
    "distance": "min_radius <= r <= sensing_radius",
    "speed": "|u| <= U_leader",
    "acceleration": "|du/dt| <= max_accel",
    "connectivity": "sensing graph leader semi-connected",
}
"""Each guarantee's rule, as the report states it (Theorems 1-4 and the connectivity theorem)."""

PER_FOLLOWER = GUARANTEES[:3]
"""The guarantees monitored follower by follower; the rows of the first-violation arrays."""
DISTANCE, SPEED, ACCEL = range(len(PER_FOLLOWER))

VIOLATION_TOLERANCE = 1e-9
"""Relative slack before a bound counts as broken: floating-point rounding is not a violation."""
LIMIT = 1.0 + VIOLATION_TOLERANCE
"""The largest ratio to a bound that still counts as kept."""
