"""Figures of a flexible-tether run from its files (nodes.npz, timeseries.csv), never from solver state.

- ``tether_shape.png``: the tether at chosen instants in the local orbital frame of the centre of
  mass (along-track e_t = e_n x e_r, out-of-plane e_n = orbit normal, radial e_r), positions
  relative to the centre of mass, true scale (in-plane and out-of-plane views), and the lateral
  deviation of each node from the straight mother-to-end chord, where the bowing shows.
- ``tether_dynamics.png``: libration angles (and the amplitude the current law watches, with the
  current-off spans shaded), the largest tension, and the tension along the tether versus time.
- ``tether_shape.gif`` (``animate=True``): the shape over the run (matplotlib's PillowWriter).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from edt_exudyn.engine.outputs import read_timeseries

MAX_FRAMES = 150


def _plt():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def orbital_frame_coordinates(node_positions_m, cm_position_m, cm_velocity_m_s):
    """Node positions relative to the centre of mass in its orbital frame: (..., nodes, 3) as
    (along-track, out-of-plane, radial) in m."""
    r = np.asarray(cm_position_m, dtype=float)
    v = np.asarray(cm_velocity_m_s, dtype=float)
    e_r = r / np.linalg.norm(r, axis=-1, keepdims=True)
    h = np.cross(r, v)
    e_n = h / np.linalg.norm(h, axis=-1, keepdims=True)
    e_t = np.cross(e_n, e_r)
    d = np.asarray(node_positions_m, dtype=float) - r[..., None, :]
    return np.stack([np.einsum("...ki,...i->...k", d, e) for e in (e_t, e_n, e_r)], axis=-1)


def chord_deviation_m(local):
    """Distance (m) of every node from the straight line through the two end nodes, (..., nodes)."""
    a, b = local[..., :1, :], local[..., -1:, :]
    u = (b - a) / np.linalg.norm(b - a, axis=-1, keepdims=True)
    d = local - a
    return np.linalg.norm(d - np.sum(d * u, axis=-1, keepdims=True) * u, axis=-1)


def _instants(t_s, instants):
    if instants is None:
        return np.unique(np.linspace(0, t_s.size - 1, min(6, t_s.size)).round().astype(int))
    idx = [int(np.argmin(np.abs(t_s - t))) for t in instants]
    return np.unique(idx)


def plot_flexible(rundir, *, instants=None, animate=False, nodes=None, ts=None) -> list[Path]:
    """Draw the flexible-run figures of ``rundir``; ``instants`` (s since the epoch) picks the
    shapes to draw (default: six evenly spread samples). ``nodes`` (nodes.npz's arrays) and
    ``ts`` (the time series) are read from ``rundir`` unless given (``Result.plot``). Returns the
    files written."""
    rundir = Path(rundir)
    if nodes is None:
        with np.load(rundir / "nodes.npz") as z:
            nodes = {k: z[k] for k in z.files}
    data = nodes
    ts = read_timeseries(rundir) if ts is None else ts
    t_s = data["t_s"]
    local = orbital_frame_coordinates(data["node_positions_m"], data["cm_position_m"], data["cm_velocity_m_s"])
    name = rundir.name
    out = [_shape_figure(rundir / "tether_shape.png", name, local, t_s, _instants(t_s, instants)),
           _dynamics_figure(rundir / "tether_dynamics.png", name, data, ts, t_s)]
    if animate:
        out.append(animate_shape(rundir, local, t_s, name))
    return out


def _shape_figure(path, name, local, t_s, chosen) -> Path:
    """tether_shape.png: the tether at the samples ``chosen``, in-plane, out-of-plane, and its bowing."""
    plt = _plt()
    fig, axes = plt.subplots(1, 3, figsize=(13, 5))
    s = np.linspace(0.0, 1.0, local.shape[1])
    for i in chosen:
        label = f"t = {t_s[i] / 3600.0:.2f} h"
        axes[0].plot(local[i, :, 0], local[i, :, 2], "-o", ms=2, lw=1, label=label)
        axes[1].plot(local[i, :, 1], local[i, :, 2], "-o", ms=2, lw=1, label=label)
        axes[2].plot(s, chord_deviation_m(local[i]), "-o", ms=2, lw=1, label=label)
    axes[0].set_xlabel("along-track (m)")
    axes[0].set_ylabel("radial (m)")
    axes[0].set_title("in-plane view")
    axes[1].set_xlabel("out-of-plane (m)")
    axes[1].set_ylabel("radial (m)")
    axes[1].set_title("out-of-plane view")
    for ax in axes[:2]:
        ax.set_aspect("equal", adjustable="datalim")
    axes[2].set_xlabel("node (fraction of the tether, mother = 0)")
    axes[2].set_ylabel("distance from the end-to-end chord (m)")
    axes[2].set_title("bowing")
    for ax in axes:
        ax.grid(alpha=0.3)
    axes[2].legend(fontsize=8)
    fig.suptitle(f"{name}: tether shape relative to the centre of mass, local orbital frame")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def _dynamics_figure(path, name, data, ts, t_s) -> Path:
    """tether_dynamics.png: libration (current-off spans shaded), the largest tension, and the
    tension along the tether, on one time axis."""
    plt = _plt()
    t_h = t_s / 3600.0
    tension = np.asarray(data["tension_N"], dtype=float)
    # a colour-bar column beside every row (empty above), so the three time axes line up exactly
    fig = plt.figure(figsize=(9, 9))
    grid = fig.add_gridspec(3, 2, width_ratios=(40, 1), wspace=0.05)
    axes = [fig.add_subplot(grid[0, 0])]
    axes += [fig.add_subplot(grid[k, 0], sharex=axes[0]) for k in (1, 2)]
    ax = axes[0]
    ax.plot(t_h, ts["libration_inplane_deg"][: t_h.size], lw=0.8, label="in-plane")
    ax.plot(t_h, ts["libration_outplane_deg"][: t_h.size], lw=0.8, label="out-of-plane")
    if "libration_amplitude_deg" in ts:
        ax.plot(t_h, ts["libration_amplitude_deg"][: t_h.size], lw=0.8, ls="--", label="amplitude")
    if "current_on" in data and np.any(data["current_on"] == 0.0):
        off = data["current_on"] == 0.0
        ax.fill_between(t_h, 0, 1, where=off, transform=ax.get_xaxis_transform(), color="0.85",
                        label="current off")
    ax.set_ylabel("libration (deg)")
    ax.margins(y=0.25)                 # head room: the legend above the curves, every curve inside
    ax.legend(fontsize=8, loc="lower center", bbox_to_anchor=(0.5, 1.0), ncols=4, frameon=False)
    axes[1].plot(t_h, tension.max(axis=1), lw=0.8)
    axes[1].set_ylabel("max tension (N)")
    # element k drawn from k - 1/2 to k + 1/2: its tick sits at its centre
    elements = np.arange(tension.shape[1] + 1) - 0.5
    mesh = axes[2].pcolormesh(_edges(t_h), elements, tension.T, shading="flat", cmap="viridis")
    fig.colorbar(mesh, cax=fig.add_subplot(grid[2, 1]), label="tension (N)")
    from matplotlib.ticker import MaxNLocator
    axes[2].yaxis.set_major_locator(MaxNLocator(integer=True))
    axes[2].set_ylabel("element (mother = 0)")
    axes[2].set_xlabel("time since epoch (h)")
    for ax in axes:
        ax.grid(alpha=0.3)
    for ax in axes[:2]:
        ax.tick_params(labelbottom=False)
    fig.suptitle(f"{name}: libration and tension")
    fig.subplots_adjust(left=0.1, right=0.9, top=0.9, bottom=0.07, hspace=0.25)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def _edges(t):
    """Cell edges around sample times (for pcolormesh)."""
    if t.size == 1:
        return np.array([t[0] - 0.5, t[0] + 0.5])
    mid = 0.5 * (t[1:] + t[:-1])
    return np.r_[t[0] - (mid[0] - t[0]), mid, t[-1] + (t[-1] - mid[-1])]


def animate_shape(rundir, local, t_s, name) -> Path:
    """GIF of the tether in the local orbital frame (in-plane and out-of-plane views)."""
    from matplotlib.animation import FuncAnimation, PillowWriter
    plt = _plt()
    frames = np.unique(np.linspace(0, t_s.size - 1, min(MAX_FRAMES, t_s.size)).round().astype(int))
    fig, axes = plt.subplots(1, 2, figsize=(9, 5))
    span = np.nanmax(np.abs(local)) * 1.05
    lines = []
    for ax, j, xlabel in ((axes[0], 0, "along-track (m)"), (axes[1], 1, "out-of-plane (m)")):
        ax.set_xlim(-span, span)
        ax.set_ylim(-span, span)
        ax.set_aspect("equal")
        ax.set_xlabel(xlabel)
        ax.set_ylabel("radial (m)")
        ax.grid(alpha=0.3)
        lines.append(ax.plot([], [], "-o", ms=2, lw=1)[0])
    title = fig.suptitle("")

    def draw(i):
        lines[0].set_data(local[i, :, 0], local[i, :, 2])
        lines[1].set_data(local[i, :, 1], local[i, :, 2])
        title.set_text(f"{name}: t = {t_s[i] / 3600.0:.2f} h")
        return lines

    anim = FuncAnimation(fig, draw, frames=frames, blit=False)
    path = Path(rundir) / "tether_shape.gif"
    anim.save(path, writer=PillowWriter(fps=10))
    plt.close(fig)
    return path
