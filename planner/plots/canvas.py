"""Where a figure is drawn and written: the one choice of matplotlib's backend (Agg: files only,
no display, safe in worker processes and threads), the one atomic PNG writer, and the axes every
cost figure shares.

Every figure module of the project imports `save_figure` from here, so the backend is chosen
before any figure is made.
"""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from aircraft.fileio import write_with  # noqa: E402
from aircraft.units import G0_M_PER_S2  # noqa: E402


def save_figure(fig, path: Path, laid_out: bool = False, close: bool = True) -> Path:
    """PNG written atomically (aircraft.fileio); the figure is closed either way, unless not
    `close` (a figure redrawn for the next file).

    The canvas is cropped to what is drawn (`bbox_inches="tight"`), unless `laid_out`: the
    figure's own layout (tight_layout, fixed margins) already fills it, and the crop would only
    add another full draw (about a fifth of a tight-laid-out flight figure's time)."""
    crop = None if laid_out else "tight"
    try:
        return write_with(path, lambda tmp: fig.savefig(tmp, format="png", dpi=120, bbox_inches=crop),
                          suffix=".png.tmp")
    finally:
        if close:
            plt.close(fig)


def kg_axis(ax):
    """A kg/km axis on the right of a cost axis in N/km (N/km / g0)."""
    sec = ax.secondary_yaxis("right", functions=(lambda n: n / G0_M_PER_S2, lambda k: k * G0_M_PER_S2))
    sec.set_ylabel("cost (kg/km)")
    return sec
