"""The rig's two bearing planes and its four position channels, named once: every room
(rig, records, simulation, analysis, fitting) reads them from here."""
from __future__ import annotations

PLANES = ("A", "B")                                                  # the bearing planes, drive end first
POSITION_COLUMNS = tuple(f"{axis}_{plane}" for plane in PLANES for axis in "xy")   # x_A, y_A, x_B, y_B
