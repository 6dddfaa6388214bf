"""The picture of a rig (``rotordrop rig show RIG --out DIR``, docs/rig_commands.md): one
self-contained page, ``DIR/rig.html``, made with the report machinery (rotordrop/output/
report.py: matplotlib PNGs embedded as data URIs, the same style and atomic write).

Contents: the rotor's half-section (shaft outline with its bore, the disks, the AMBs, the
backup bearings, the sensors and the centre of gravity), the numbers of ``rig check``,
the levitated mode shapes, and the Campbell diagram over 0 .. 1.2 x speed0 with the
operating speed and the critical speeds marked.
"""
from __future__ import annotations

import html
import math
from pathlib import Path

import numpy as np
from matplotlib.patches import Circle, Polygon, Rectangle
from scipy.interpolate import CubicHermiteSpline

from ..analysis.rig_summary import Campbell, RigSummary, shaft_outline
from ..rig import Rig
from .page_kit import check_page_folder, figure_png, html_table, image_tag, page_head, plt, write_page

PAGE_NAME = "rig.html"
MM = 1e3     # drawings in millimetres
UM = 1e6
SHAFT_COLOUR = "#b8bec6"
DISK_COLOUR = "#8c96a3"
AMB_COLOUR = "#d9480f"
BEARING_COLOUR = "#1f4e9c"
SENSOR_COLOUR = "#2b8a3e"
MODE_COLOURS = ("#1f4e9c", "#d9480f", "#2b8a3e", "#7048e8", "#e67700", "#0b7285")


# ----- geometry for the drawing ---------------------------------------------------------------

def outer_radius_at(outline, z: float) -> float:
    """Shaft outer radius at z, m (the larger one at a step)."""
    radii = [outer / 2 for z0, z1, outer, _ in outline if z0 - 1e-9 <= z <= z1 + 1e-9]
    return max(radii) if radii else 0.0


def disk_shape(disk, bore_radius: float) -> tuple[float, float] | None:
    """(outer radius, width), m, of the uniform annulus on the shaft (bore = the shaft's
    outer radius) with the disk's mass, Ip and Id: Ip = m (ro^2 + ri^2) / 2,
    Id = m (3 (ro^2 + ri^2) + h^2) / 12.  None when no such annulus exists."""
    if disk.mass <= 0:
        return None
    squares = 2 * disk.Ip / disk.mass                 # ro^2 + ri^2
    outer2 = squares - bore_radius ** 2
    width2 = 12 * disk.Id / disk.mass - 3 * squares
    if outer2 <= bore_radius ** 2 or width2 <= 0:
        return None
    return math.sqrt(outer2), math.sqrt(width2)


def _half_section(ax, z0, z1, r_in, r_out, colour, hatch, **kw):
    for sign in (1, -1):
        lo, hi = sorted((sign * r_in * MM, sign * r_out * MM))
        ax.add_patch(Rectangle((z0 * MM, lo), (z1 - z0) * MM, hi - lo, facecolor=colour,
                               edgecolor="k", hatch=hatch, lw=0.8, **kw))


def draw_rotor(ax, rig: Rig, summary: RigSummary | None = None, labels: bool = True) -> float:
    """The rotor's half-section on ax (z and radius in mm); returns the drawing's radius
    extent, mm."""
    outline = shaft_outline(rig)
    unit = max(outer for _, _, outer, _ in outline)          # m, the largest shaft diameter
    for z0, z1, outer, inner in outline:
        _half_section(ax, z0, z1, inner / 2, outer / 2, SHAFT_COLOUR, "///", zorder=2)
        if inner > 0:   # the bore, left open
            ax.add_patch(Rectangle((z0 * MM, -inner / 2 * MM), (z1 - z0) * MM, inner * MM,
                                   facecolor="white", edgecolor="k", lw=0.5, zorder=2))
    top = {}   # z -> outermost radius drawn there, m
    for d in rig.disks:
        bore = outer_radius_at(outline, d.z)
        shape = disk_shape(d, bore)
        if shape is None:   # no annulus has these inertias: a plain marker
            ax.plot([d.z * MM] * 2, [-1.5 * unit * MM, 1.5 * unit * MM], color=DISK_COLOUR, lw=3, zorder=3)
            top[d.z] = 1.5 * unit
        else:
            radius, width = shape
            _half_section(ax, d.z - width / 2, d.z + width / 2, bore, radius, DISK_COLOUR, "\\\\", zorder=3)
            top[d.z] = radius
    extent = max([unit] + list(top.values()))
    for a in rig.ambs:     # stator above and below the rotor at the AMB node, one air gap out
        local = 2 * outer_radius_at(outline, a.z)   # symbols scale with the shaft where they sit
        r0 = max(outer_radius_at(outline, a.z), top.get(a.z, 0.0)) + 0.05 * local
        height, width = 0.9 * local, 1.2 * local
        _half_section(ax, a.z - width / 2, a.z + width / 2, r0, r0 + height, AMB_COLOUR, "", zorder=4, alpha=0.9)
        for sign in (1, -1):   # the coil windings
            ax.plot([(a.z - width / 2) * MM, (a.z + width / 2) * MM], [sign * r0 * MM, sign * (r0 + height) * MM],
                    color="white", lw=0.8, zorder=5)
        top[a.z] = r0 + height
        if labels:
            ax.annotate(f"AMB {a.name}", (a.z * MM, (r0 + height) * MM), xytext=(0, 3),
                        textcoords="offset points", ha="center", va="bottom", fontsize=9, color=AMB_COLOUR)
    clearance = rig.backup_bearing_model.clearance
    for b in rig.backup_bearings:   # ball bearing: outer race box with a ball, the clearance out
        r0 = outer_radius_at(outline, b.z) + clearance
        local = 2 * outer_radius_at(outline, b.z)
        height, width = 0.7 * local, 0.6 * local
        for sign in (1, -1):
            lo = r0 if sign > 0 else -(r0 + height)
            ax.add_patch(Rectangle(((b.z - width / 2) * MM, lo * MM), width * MM, height * MM,
                                   facecolor="white", edgecolor=BEARING_COLOUR, lw=1.2, zorder=4))
            ax.add_patch(Circle((b.z * MM, sign * (r0 + height / 2) * MM), 0.3 * height * MM,
                                facecolor=BEARING_COLOUR, zorder=5))
        top[b.z] = max(top.get(b.z, 0.0), r0 + height)
        if labels:
            ax.annotate(f"backup bearing {b.name}", (b.z * MM, -(r0 + height) * MM), xytext=(0, -4),
                        textcoords="offset points", ha="center", va="top", fontsize=8, color=BEARING_COLOUR)
    for s in rig.sensors:   # a triangle pointing at the journal from above
        local = 2 * outer_radius_at(outline, s.z)
        r0 = max(top.get(s.z, 0.0), outer_radius_at(outline, s.z)) + 0.15 * local
        tri = np.array([[s.z, r0], [s.z - 0.25 * local, r0 + 0.45 * local], [s.z + 0.25 * local, r0 + 0.45 * local]])
        ax.add_patch(Polygon(tri * MM, closed=True, facecolor=SENSOR_COLOUR, edgecolor="k", lw=0.5, zorder=5))
        if labels:
            ax.annotate(f"sensor {s.name}", (s.z * MM, (r0 + 0.45 * local) * MM), xytext=(0, 2),
                        textcoords="offset points", ha="center", va="bottom", fontsize=8, color=SENSOR_COLOUR)
        extent = max(extent, r0 + 0.45 * local)
    extent = max([extent] + list(top.values()))
    if labels:   # disk names under whatever is drawn at their z
        for d in rig.disks:
            lowest = max((r for z, r in top.items() if abs(z - d.z) < 0.02 * rig.shaft.length), default=top[d.z])
            ax.annotate(d.name, (d.z * MM, -lowest * MM), xytext=(0, -4 if lowest == top[d.z] else -14),
                        textcoords="offset points", ha="center", va="top", fontsize=8, color="#333333")
    ax.axhline(0.0, color="k", lw=0.6, ls=(0, (8, 3, 2, 3)), zorder=6)      # the axis
    if summary is not None:
        z = summary.centre_of_gravity_z_m * MM
        r = 0.35 * min(outer for _, _, outer, _ in outline) * MM
        ax.add_patch(Circle((z, 0), r, facecolor="white", edgecolor="k", lw=1.0, zorder=7))
        ax.add_patch(Rectangle((z, 0), r * 0.7, r * 0.7, facecolor="k", zorder=8, clip_on=True))
        ax.add_patch(Rectangle((z - r * 0.7, -r * 0.7), r * 0.7, r * 0.7, facecolor="k", zorder=8))
        if labels:
            ax.annotate("CG", (z - r, 0), xytext=(-3, 0), textcoords="offset points", ha="right", va="center",
                        fontsize=8, zorder=9, bbox={"facecolor": "white", "edgecolor": "none", "pad": 1})
    return extent * MM


def plot_silhouette(rig: Rig, summary: RigSummary) -> str:
    length = rig.shaft.length * MM
    fig, ax = plt.subplots(figsize=(12, 4.6))
    extent = draw_rotor(ax, rig, summary)
    ax.set_xlim(-0.04 * length, 1.04 * length)
    ax.set_ylim(-1.35 * extent, 1.35 * extent)
    ax.set_aspect("equal")
    ax.set_xlabel("z, mm (end A at 0)")
    ax.set_ylabel("radius, mm")
    ax.set_title(f"Rotor of rig {rig.name}: half-section; {summary.mass_kg:.4g} kg, "
                 f"CG at z = {summary.centre_of_gravity_z_m * MM:.4g} mm", fontsize=10)
    ax.grid(alpha=0.25)
    return figure_png(fig)


def plot_mode_shapes(rig: Rig, summary: RigSummary) -> str:
    """The levitated modes, w against z in one bending plane (max |w| = 1), smooth
    between the nodes (cubic Hermite with the nodal rotations)."""
    modes = summary.levitated_modes
    count = modes.shape[1]
    rows = math.ceil(count / 3)
    fig, axes = plt.subplots(rows, 3, figsize=(12, 2.9 * rows), sharex=True, sharey=True, squeeze=False)
    z = summary.node_z
    fine = np.linspace(z[0], z[-1], 400)
    for k, ax in enumerate(axes.flat):
        if k >= count:
            ax.axis("off")
            continue
        shape = CubicHermiteSpline(z, modes[0::2, k], modes[1::2, k])(fine)
        ax.axhline(0.0, color="#999999", lw=0.8)
        for a in rig.ambs:
            ax.axvline(a.z * MM, color=AMB_COLOUR, lw=2.5, alpha=0.35)
        for b in rig.backup_bearings:
            ax.axvline(b.z * MM, color=BEARING_COLOUR, lw=1.0, ls=":")
        for d in rig.disks:
            ax.axvline(d.z * MM, color=DISK_COLOUR, lw=0.8, ls="--")
        ax.plot(fine * MM, shape, color=MODE_COLOURS[k % len(MODE_COLOURS)], lw=2)
        ax.plot(z * MM, modes[0::2, k], "o", ms=2.5, color="k")
        ax.set_title(f"mode {k + 1}: {summary.levitated_hz[k]:.4g} Hz", fontsize=10)
        ax.set_ylim(-1.15, 1.15)
        ax.grid(alpha=0.3)
    for ax in axes[-1]:
        ax.set_xlabel("z, mm")
    for ax in axes[:, 0]:
        ax.set_ylabel("w / max|w|")
    fig.suptitle("Levitated mode shapes at standstill (undamped, one bending plane); "
                 "orange: AMBs, blue dotted: backup bearings, grey dashed: disks", fontsize=10)
    fig.tight_layout()
    return figure_png(fig)


def campbell_lines(data: Campbell) -> int:
    """How many modes the diagram draws: those starting below twice the highest 1x
    frequency of the range (the ones the speed range can meet), at least three."""
    reach = 2 * data.speed_rad_s[-1] / (2 * math.pi)
    return max(3, int(np.sum(data.forward_hz[0] <= reach)))


def plot_campbell(data: Campbell) -> str:
    rpm = data.speed_rad_s * 60 / (2 * math.pi)
    count = min(campbell_lines(data), data.forward_hz.shape[1])
    fig, ax = plt.subplots(figsize=(11, 5.5))
    for k in range(count):
        colour = MODE_COLOURS[k % len(MODE_COLOURS)]
        ax.plot(rpm, data.forward_hz[:, k], color=colour, lw=1.8, label=f"mode {k + 1} forward")
        ax.plot(rpm, data.backward_hz[:, k], color=colour, lw=1.4, ls="--", label=f"mode {k + 1} backward")
    ax.plot(rpm, data.speed_rad_s / (2 * math.pi), color="k", lw=1.2, ls="-.", label="1x (synchronous)")
    operating = data.operating_speed_rad_s * 60 / (2 * math.pi)
    ax.axvline(operating, color="#c92a2a", lw=1.5, label=f"operating speed {operating:.5g} rpm")
    groups = []   # crossings within 2 % of each other share one label
    for c in data.critical_speeds:
        ax.plot(c["rpm"], c["frequency_hz"], "o", mfc="none", ms=9, mew=1.6,
                mec="#c92a2a" if c["direction"] == "forward" else "#868e96")
        if groups and c["rpm"] < 1.02 * groups[-1][0]["rpm"]:
            groups[-1].append(c)
        else:
            groups.append([c])
    for i, group in enumerate(groups):
        names = ", ".join(f"{c['direction'][0].upper()}{c['mode']}" for c in group)
        ax.annotate(f"{group[0]['rpm']:.0f} rpm ({names})", (group[0]["rpm"], group[0]["frequency_hz"]),
                    xytext=(8, 10 if i % 2 else -16), textcoords="offset points", fontsize=8,
                    bbox={"facecolor": "white", "edgecolor": "none", "alpha": 0.8, "pad": 1})
    top = np.nanmax([np.nanmax(data.forward_hz[:, :count]), data.speed_rad_s[-1] / (2 * math.pi)])
    ax.set_xlim(0, rpm[-1])
    ax.set_ylim(0, 1.1 * top)
    ax.set_xlabel("rotor speed, rpm")
    ax.set_ylabel("whirl frequency, Hz")
    ax.set_title("Campbell diagram on the AMBs (damped; solid forward, dashed backward whirl; "
                 "circles: critical speeds, F forward, B backward)", fontsize=10)
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    ax.grid(alpha=0.3)
    return figure_png(fig)


# ----- the page ---------------------------------------------------------------------------

def _micrometres(value_m: float) -> str:
    text = f"{value_m * UM:.3f}"
    return "0.000" if text == "-0.000" else text   # round-off about an undeflected AMB


def summary_tables(rig: Rig, summary: RigSummary) -> list[str]:
    """The numbers of ``rig check`` as HTML tables."""
    parts = [html_table(["quantity", "value", "unit"], [
        ["rotor mass", summary.mass_kg, "kg"],
        ["centre of gravity z", summary.centre_of_gravity_z_m, "m"],
        *[[f"lift of AMB {name}", value, "N"] for name, value in summary.lift_n.items()],
        ["AMB stiffness per axis", rig.amb_model.stiffness, "N/m"],
        ["operating speed", rig.scenario.speed0, "rad/s"],
        ["operating speed", f"{rig.scenario.speed0 * 60 / (2 * math.pi):.0f}", "rpm"]])]
    parts.append("<h3>Static sag on the AMBs (gravity and lift)</h3>")
    parts.append(html_table(["station", "x, um", "y, um"],
                            [[name, _micrometres(x), _micrometres(y)] for name, (x, y) in summary.static_sag_m.items()]))
    parts.append("<h3>Natural frequencies at standstill (undamped, x/y pairs once)</h3>")
    parts.append(html_table(["mode", "free-free bending, Hz", "levitated on the AMBs, Hz"],
                            [[k + 1, f, g] for k, (f, g) in enumerate(zip(summary.free_free_hz, summary.levitated_hz))]))
    return parts


def render_rig_page(rig: Rig, summary: RigSummary, data: Campbell) -> str:
    parts = [page_head(f"Rig {rig.name}"), f"<h1>Rig <code>{html.escape(rig.name)}</code></h1>",
             f"<p>Rig file: {html.escape(rig.source)}</p>",
             "<h2>Rotor</h2>" + image_tag(plot_silhouette(rig, summary), "rotor half-section"),
             ("<p class='note'>Disks are drawn as the uniform annulus on the shaft with their mass, Ip and Id; "
              "AMB stators (orange), backup bearings (blue, one clearance out) and sensors (green) at their z.</p>"),
             "<h2>What the rig builds</h2>", *summary_tables(rig, summary),
             "<h2>Levitated mode shapes</h2>" + image_tag(plot_mode_shapes(rig, summary), "mode shapes"),
             "<h2>Campbell diagram</h2>" + image_tag(plot_campbell(data), "Campbell diagram")]
    rows = [[c["direction"], c["mode"], c["speed_rad_s"], c["rpm"], c["frequency_hz"], 100 * c["margin"]]
            for c in data.critical_speeds]
    parts.append(html_table(["critical speed: whirl", "mode", "speed, rad/s", "speed, rpm", "frequency, Hz",
                             "separation from the operating speed, %"], rows)
                 if rows else "<p>No line crosses the 1x line below 1.2 x the operating speed.</p>")
    parts.append(html_table(["mode", "forward whirl at the operating speed, Hz", "backward whirl, Hz"],
                            [[k + 1, f, b] for k, (f, b) in
                             enumerate(zip(data.operating_forward_hz, data.operating_backward_hz))]))
    parts.append("<p class='note'>Frequencies from the rotor FMU's FE model (Timoshenko elements, disks "
                 "lumped at nodes). The Campbell diagram uses the shaft damping and the AMBs' stiffness and "
                 "damping; the standstill tables are undamped. See docs/rig_commands.md.</p></body></html>")
    return "\n".join(parts)


def write_rig_page(rig: Rig, summary: RigSummary, data: Campbell, folder: str | Path) -> Path:
    """Write ``folder/rig.html`` atomically and return its path."""
    check_page_folder(folder, "--out")
    return write_page(render_rig_page(rig, summary, data), folder, PAGE_NAME)
