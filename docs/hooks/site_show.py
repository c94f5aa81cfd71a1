"""``svg(fig)``: a matplotlib figure as inline SVG, for the tutorials' executed blocks.

A block that prints it is marked ``html="on"``. Text stays text, and the ids are salted and
the date left out, so a rebuild gives the same page. (It returns the text rather than
printing it: markdown-exec captures the ``print`` of the block itself, not of the modules
it calls.)
"""

from __future__ import annotations

import io

import matplotlib

matplotlib.use("Agg")
matplotlib.rcParams.update({"svg.fonttype": "none", "svg.hashsalt": "hav-sim-docs", "figure.dpi": 100})

import matplotlib.pyplot as plt  # noqa: E402


def svg(fig) -> str:
    """The figure as SVG text; the figure is closed."""
    buf = io.StringIO()
    fig.savefig(buf, format="svg", bbox_inches="tight", metadata={"Date": None})
    plt.close(fig)
    return buf.getvalue()
