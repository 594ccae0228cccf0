"""The one figure style of the report: fonts, grid, the study's series, vertiport colours.

Colours come from Okabe and Ito's palette (:mod:`deepdispatch.palette`); every method
keeps the one colour and marker the registry gives it (:func:`deepdispatch.registry.style`)
in every figure, so a reader can also tell methods apart in greyscale. Sequential data
(gap heat maps, passenger counts) use ``cividis``, designed to be perceptually uniform for
colour-blind readers.
"""

from __future__ import annotations

from contextlib import contextmanager
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402

from deepdispatch.palette import OKABE_ITO  # noqa: E402

__all__ = [
    "STUDY_STYLE",
    "SEQUENTIAL_CMAP",
    "RECHARGE_SYMBOL",
    "vertiport_colour",
    "figure_style",
    "save_figure",
]


# The study's published values: grey, dashed, hollow markers.
STUDY_STYLE = {"color": "#7F7F7F", "linestyle": "--", "markerfacecolor": "none"}
SEQUENTIAL_CMAP = "cividis"
RECHARGE_SYMBOL = "\u26a1"  # in DejaVu Sans, matplotlib's default font

_VERTIPORT_COLOURS = [
    OKABE_ITO["sky_blue"], OKABE_ITO["orange"], OKABE_ITO["bluish_green"],
    OKABE_ITO["reddish_purple"], OKABE_ITO["yellow"], OKABE_ITO["blue"], OKABE_ITO["vermillion"],
]

RC = {
    "font.family": "DejaVu Sans",
    "font.size": 9,
    "axes.titlesize": 10,
    "axes.labelsize": 9,
    "legend.fontsize": 8,
    "xtick.labelsize": 8,
    "ytick.labelsize": 8,
    "axes.spines.top": False,
    "axes.spines.right": False,
    "axes.grid": True,
    "grid.alpha": 0.3,
    "grid.linewidth": 0.5,
    "lines.linewidth": 1.4,
    "lines.markersize": 5,
    "savefig.bbox": "tight",
    "pdf.fonttype": 42,  # embed TrueType: editable text in the PDFs
}


def vertiport_colour(vertiport_id: int) -> str:
    """Fill colour of vertiport ``vertiport_id``.

    Parameters
    ----------
    vertiport_id : int
        A vertiport id (1..M); the colours repeat after seven.

    Returns
    -------
    str
        The hex colour, from Okabe and Ito's palette.
    """
    return _VERTIPORT_COLOURS[(int(vertiport_id) - 1) % len(_VERTIPORT_COLOURS)]


@contextmanager
def figure_style():
    """Draw with the report's figure style (:data:`RC`) within the ``with`` block.

    Yields
    ------
    None
        Nothing; matplotlib's previous settings come back on exit.
    """
    with plt.rc_context(RC):
        yield


def save_figure(fig, png: str | Path, pdf: str | Path | None = None, dpi: int = 300) -> None:
    """Write ``fig`` as PNG at ``dpi`` and, if given, as PDF; then close it.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure.
    png : str or Path
        The PNG file; parent folders are created.
    pdf : str or Path, optional
        The PDF file, if one is wanted; parent folders are created.
    dpi : int, default 300
        Resolution of the PNG.
    """
    for p in (png, pdf):
        if p is not None:
            Path(p).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(png, dpi=dpi)
    if pdf is not None:
        fig.savefig(pdf)
    plt.close(fig)
