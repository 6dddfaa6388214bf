"""The backup-bearing FMU alone in fmpy, driven by a prescribed journal orbit.

No rotor, no master: ``fmpy.simulate_fmu`` steps backup_bearing.fmu and feeds it an input
table, the way any FMI tool can test the FMU by itself.  The orbit is synthetic: the
journal whirls forward about the bearing centre while its radius grows from inside the
clearance to a few micrometres beyond it and then stays there, so the contact opens,
closes and settles into a steady rub.  The table holds the positions with their exact
velocities and accelerations (the FMU predicts the journal inside a step from them).

    python examples/bearing_alone.py                    # print the contact force
    python examples/bearing_alone.py --plot force.png   # and plot it (needs matplotlib)
    python examples/bearing_alone.py --fmu my/backup_bearing.fmu

Ports: docs/ports.md; other tools: docs/other_tools.md.
"""
from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np

CLEARANCE = 0.25e-3          # m, the FMU's default (reference rig)
FRICTION = {"friction_coefficient": 0.1}   # so the rub also spins the inner race up
OUTPUTS = ["force.x", "force.y", "normal_force", "gap", "race.spin", "mount_force.x", "mount_force.y"]


def journal_orbit(t_end: float = 0.03, whirl_hz: float = 25.0, start_radius: float = 0.8 * CLEARANCE,
                  end_radius: float = CLEARANCE + 12e-6, ramp_time: float = 0.015, spin: float = 1000.0,
                  samples: int = 3001) -> np.ndarray:
    """Input table for fmpy: a forward whirl whose radius ramps smoothly (cosine) from
    ``start_radius`` to ``end_radius`` over ``ramp_time`` and then holds."""
    t = np.linspace(0.0, t_end, samples)
    omega = 2 * math.pi * whirl_hz
    ramp = np.clip(t / ramp_time, 0.0, 1.0)
    blend = 0.5 - 0.5 * np.cos(math.pi * ramp)              # 0 -> 1, zero slope at both ends
    dblend = np.where(t < ramp_time, 0.5 * math.pi / ramp_time * np.sin(math.pi * ramp), 0.0)
    ddblend = np.where(t < ramp_time, 0.5 * (math.pi / ramp_time) ** 2 * np.cos(math.pi * ramp), 0.0)
    r = start_radius + (end_radius - start_radius) * blend
    dr = (end_radius - start_radius) * dblend
    ddr = (end_radius - start_radius) * ddblend
    c, s = np.cos(omega * t), np.sin(omega * t)
    table = np.zeros(len(t), dtype=[("time", float), ("journal.x", float), ("journal.y", float),
                                    ("journal.vx", float), ("journal.vy", float), ("journal.ax", float),
                                    ("journal.ay", float), ("journal.spin", float),
                                    ("journal.effective_mass", float)])
    table["time"] = t
    table["journal.x"], table["journal.y"] = r * c, r * s
    table["journal.vx"] = dr * c - r * omega * s
    table["journal.vy"] = dr * s + r * omega * c
    table["journal.ax"] = (ddr - r * omega ** 2) * c - 2 * dr * omega * s
    table["journal.ay"] = (ddr - r * omega ** 2) * s + 2 * dr * omega * c
    table["journal.spin"] = spin
    table["journal.effective_mass"] = 0.0    # a prescribed motion does not react to the force
    return table


def run(fmu_path: str | Path, orbit: np.ndarray | None = None, step_size: float = 2e-5,
        parameters: dict | None = None):
    """Simulate the bearing FMU alone over the orbit; return fmpy's result array."""
    from fmpy import simulate_fmu
    orbit = journal_orbit() if orbit is None else orbit
    return simulate_fmu(str(fmu_path), start_time=0.0, stop_time=float(orbit["time"][-1]), step_size=step_size,
                        output_interval=step_size, input=orbit, output=OUTPUTS, start_values=parameters or {},
                        validate=False)


def default_fmu() -> Path:
    """The bearing FMU of the current sources (built into the rotordrop cache if needed)."""
    from rotordrop.simulation.fmu_cache import ensure_fmus
    return ensure_fmus()["backup_bearing"]


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--fmu", default=None, help="backup_bearing.fmu (default: build from the sources)")
    parser.add_argument("--plot", default=None, metavar="PNG", help="save a plot of the contact force")
    args = parser.parse_args(argv)
    result = run(args.fmu or default_fmu(), parameters=FRICTION)
    t, normal = result["time"], result["normal_force"]
    in_contact = normal > 0
    print(f"{len(t)} steps of the bearing FMU over {t[-1] * 1e3:.0f} ms")
    if in_contact.any():
        print(f"first contact at {t[in_contact][0] * 1e3:.2f} ms; peak normal force {normal.max():.1f} N; "
              f"steady rub: {normal[-1]:.1f} N, gap {result['gap'][-1] * 1e6:.2f} um, "
              f"inner race spun up to {result['race.spin'][-1]:.1f} rad/s")
    else:
        print("no contact")
    for k in np.linspace(0, len(t) - 1, 7).astype(int):
        print(f"  t = {t[k] * 1e3:6.2f} ms   force = ({result['force.x'][k]:8.2f}, {result['force.y'][k]:8.2f}) N")
    if args.plot:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        fig, ax = plt.subplots(figsize=(7, 3.5))
        ax.plot(t * 1e3, result["force.x"], label="force.x")
        ax.plot(t * 1e3, result["force.y"], label="force.y")
        ax.plot(t * 1e3, normal, "k", lw=0.8, label="normal_force")
        ax.set_xlabel("t (ms)")
        ax.set_ylabel("N")
        ax.legend()
        fig.tight_layout()
        fig.savefig(args.plot, dpi=120)
        print(f"plot: {args.plot}")
    return result


if __name__ == "__main__":
    main()
