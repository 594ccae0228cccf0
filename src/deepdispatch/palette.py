"""The one palette of every figure: Okabe and Ito's eight colours.

Okabe and Ito's palette (Color Universal Design, 2008) stays distinguishable under the
common colour-vision deficiencies. Methods take their colours from it
(:mod:`deepdispatch.registry`), vertiports and the figures' other series too
(:mod:`deepdispatch.style`). No imports: the registry reads it when the command line starts.
"""

__all__ = ["OKABE_ITO"]

OKABE_ITO = {
    "black": "#000000",
    "orange": "#E69F00",
    "sky_blue": "#56B4E9",
    "bluish_green": "#009E73",
    "yellow": "#F0E442",
    "blue": "#0072B2",
    "vermillion": "#D55E00",
    "reddish_purple": "#CC79A7",
}
