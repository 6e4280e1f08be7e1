"""Errors raised on bad input, so users can catch them apart from bugs."""


class DataError(ValueError):
    """Bad input data or configuration: the message names the file, the
    column or key, the first offending row, and what to do."""


class SolverError(RuntimeError):
    """A numerical solve that did not converge; the message gives the
    solver's status and the reason."""
