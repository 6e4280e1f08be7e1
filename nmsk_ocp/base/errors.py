"""Errors raised on bad input, so users can catch them apart from bugs, and the hint that names
the key that was meant."""

import difflib
from collections.abc import Iterable


class DataError(ValueError):
    """Bad input data or configuration: the message names the file, the
    column or key, the first offending row, and what to do."""


class SolverError(RuntimeError):
    """A numerical solve that did not converge; the message gives the
    solver's status and the reason."""


def nearest_hint(key: object, known: Iterable[str]) -> str:
    """Return "; did you mean 'x'?" for the closest known key, or list them all.

    Examples
    --------
    >>> nearest_hint("hieght", ["height", "mass"])
    "; did you mean 'height'?"
    """
    known = list(known)
    match = difflib.get_close_matches(str(key), known, n=1, cutoff=0.4)
    return f"; did you mean '{match[0]}'?" if match else f"; known keys: {', '.join(known)}"
