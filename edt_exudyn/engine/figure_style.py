"""The package's figure style and how a figure is written (PNG and SVG), shared by every
module that draws (plotting.py, sweep_plots.py, libration_map.py, crosscheck.py)."""
from __future__ import annotations

from pathlib import Path

from cycler import cycler

DPI = 120
STYLE = {
    "figure.figsize": (8.0, 5.0),
    "font.size": 9,
    "axes.titlesize": 9,
    "axes.labelsize": 9,
    "axes.grid": True,
    "grid.alpha": 0.3,
    "legend.fontsize": 7,
    "legend.framealpha": 0.85,
    "lines.linewidth": 0.9,
    "axes.prop_cycle": cycler(color=["#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#17becf"]),
    "svg.fonttype": "none",
    "savefig.bbox": "tight",
}


def pyplot():
    """matplotlib.pyplot on the Agg backend with the package's figure style applied."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    plt.rcParams.update(STYLE)
    return plt


def save(fig, png_path) -> Path:
    """Write ``png_path`` and the same figure as .svg next to it; close the figure."""
    import matplotlib.pyplot as plt
    from edt_exudyn.errors import WriteError
    png_path = Path(png_path)
    try:
        png_path.parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(png_path, dpi=DPI)
        try:
            # the SVG keeps the layout the PNG computed: the constrained layout is most of a save
            fig.set_layout_engine("none")
        except RuntimeError:
            pass
        fig.savefig(png_path.with_suffix(".svg"))
    except OSError as exc:
        raise WriteError(png_path, exc, "the run's data files are complete") from None
    finally:
        plt.close(fig)
    return png_path


def readable_log(axis):
    """Plain-number labels at 1, 2 and 5 of each decade on a logarithmic axis."""
    from matplotlib.ticker import LogLocator, NullFormatter, ScalarFormatter
    axis.set_major_locator(LogLocator(subs=(1.0, 2.0, 5.0)))
    axis.set_major_formatter(ScalarFormatter())
    axis.set_minor_formatter(NullFormatter())


MIN_SAMPLES = 10       # fewer points than this in a panel: it says so rather than look empty


def note_sparse(ax, n: int, what: str) -> bool:
    """Write on ``ax`` that only ``n`` samples (``what``) are drawn, when n < MIN_SAMPLES (a short
    run, e.g. the quick campaign); returns whether it did."""
    if n >= MIN_SAMPLES:
        return False
    ax.text(0.5, 0.5, f"only {n} sample{'s' if n != 1 else ''} {what}\n(fewer than {MIN_SAMPLES}: too few "
            "to read a curve; a longer run fills this panel)", transform=ax.transAxes, ha="center", va="center",
            fontsize="small", color="0.25", bbox={"facecolor": "white", "alpha": 0.85, "edgecolor": "0.6"})
    return True
