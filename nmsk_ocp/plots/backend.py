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
