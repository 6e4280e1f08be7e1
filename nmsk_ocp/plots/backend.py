"""The drawing backend: matplotlib imported lazily, with a file backend (Agg) unless
the user chose one (``MPLBACKEND``), so figures are written on headless machines."""

from __future__ import annotations

import os


def pyplot():
    """Return ``matplotlib.pyplot`` set up for writing files.

    Examples
    --------
    >>> plt = pyplot()
    >>> fig = plt.figure(); plt.close(fig)
    """
    import matplotlib
    if os.environ.get("MPLBACKEND") is None:
        matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def save_figure(fig, path, dpi: float = 110, tight: bool = True):
    """Write ``fig`` to ``path`` at ``dpi`` pixels per inch, close it and return ``path``.

    ``tight=True`` first lays the axes out with ``fig.tight_layout()``; pass False
    when the margins are already set (``fig.subplots_adjust``).

    Examples
    --------
    >>> fig = pyplot().figure()
    >>> save_figure(fig, "/tmp/empty.png", dpi=50)        # doctest: +SKIP
    '/tmp/empty.png'
    """
    plt = pyplot()
    if tight:
        fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path
