"""``nmsk codegen --check``: export model functions as C, compile them and compare every one
(and its Jacobian) with CasADi's virtual machine on random in-range inputs.

:func:`check_model` is what the command runs; :func:`check_export` compares an export that
already exists. Both return a :class:`CodegenCheck`: the table's rows and the verdict against
:data:`~nmsk_ocp.codegen.verify.CHECK_RTOL`.

Example
-------
>>> CodegenCheck(({"function": "points", "max_abs": 0.0, "max_rel": 3e-9},), 100, 0).failed
('points',)
"""

from __future__ import annotations

import tempfile
from dataclasses import dataclass

from .config import MODEL_FUNCTIONS
from .export import export_c
from .toolchain import DEFAULT_FLAGS
from .verify import CHECK_RTOL, format_check_table

__all__ = ["CodegenCheck", "check_export", "check_model"]


@dataclass(frozen=True)
class CodegenCheck:
    """The outcome of ``nmsk codegen --check``.

    Attributes: ``rows`` (one dict per compiled function: ``function``,
    ``max_abs``, ``max_rel``, see :func:`~nmsk_ocp.codegen.verify.compare_functions`),
    ``n_samples`` and ``seed`` (the random inputs), ``rtol`` (the tolerance
    on the normwise relative error). ``failed`` names the functions above it
    (a NaN error fails), ``ok`` is True when there are none, ``text()`` is
    the report the command prints.
    """

    rows: tuple
    n_samples: int
    seed: int
    rtol: float = CHECK_RTOL

    @property
    def failed(self) -> tuple:
        return tuple(r["function"] for r in self.rows if not r["max_rel"] <= self.rtol)

    @property
    def ok(self) -> bool:
        return not self.failed

    @property
    def max_rel(self) -> float:
        """The worst normwise relative error over every function [1]."""
        return max((float(r["max_rel"]) for r in self.rows), default=0.0)

    def text(self) -> str:
        """The heading, the table (:func:`~nmsk_ocp.codegen.verify.format_check_table`) and the verdict."""
        lines = [f"compiled vs CasADi virtual machine, {self.n_samples} random in-range samples per function "
                 f"(relative error normwise per output; tolerance {self.rtol:g}):",
                 format_check_table(self.rows, self.rtol)]
        lines.append(f"FAILED: {', '.join(self.failed)}" if self.failed else f"all {len(self.rows)} functions agree")
        return "\n".join(lines)


def check_export(exported, reference, n_samples: int = 100, seed: int = 0, rtol: float = CHECK_RTOL) -> CodegenCheck:
    """Compare a compiled export with the virtual machine.

    Parameters
    ----------
    exported : ExportedCode
        A compiled export (:func:`~nmsk_ocp.codegen.export_c`).
    reference : Model, mapping or sequence of casadi.Function
        What the compiled code must agree with (the model it was exported from).
    n_samples, seed : int
        Random in-range samples per function, and their seed.
    rtol : float
        The tolerance on the normwise relative error [1].

    Returns
    -------
    CodegenCheck

    Example
    -------
    >>> out = export_c(model, ("ode_excitation",), "build/c/t", "t")       # doctest: +SKIP
    >>> check_export(out, model, n_samples=20).ok                         # doctest: +SKIP
    True
    """
    rows = exported.verify(reference, n_samples=n_samples, seed=seed)
    return CodegenCheck(tuple(rows), int(n_samples), int(seed), float(rtol))


def check_model(model, functions=MODEL_FUNCTIONS, directory=None, prefix: str = "nmsk_check",
                jacobians: bool = True, n_samples: int = 100, seed: int = 0, flags=DEFAULT_FLAGS,
                rtol: float = CHECK_RTOL) -> CodegenCheck:
    """Export ``functions`` of ``model`` as C, compile them and compare them with the virtual machine.

    Without ``directory`` the export goes to a temporary folder, removed afterwards
    (``nmsk codegen --check`` without a config: every exportable function and its
    Jacobian). The random inputs cover every state the model has (joint angles in
    their ranges [rad], activations, fibre lengths, the EMG-to-activation chain's
    states, see :func:`~nmsk_ocp.codegen.verify.random_inputs`).

    Parameters
    ----------
    model : Model
    functions : sequence of str
        Model function names (default every exportable one, :data:`MODEL_FUNCTIONS`).
    directory : path, optional
        Where the export is written (kept).
    prefix : str
        C identifier of the export's files and symbols.
    jacobians : bool
        Also compile and compare every function's Jacobian.
    n_samples, seed : int
        Random samples per function, and their seed.
    flags : sequence of str
        Compiler flags (default ``-O2``, what users build with).
    rtol : float
        The tolerance on the normwise relative error [1].

    Returns
    -------
    CodegenCheck

    Example
    -------
    >>> model = nm.build_model("consistent", height=1.75, mass=75.0)                 # doctest: +SKIP
    >>> print(check_model(model).text().splitlines()[-1])                          # doctest: +SKIP
    all 24 functions agree
    """
    if directory is None:
        with tempfile.TemporaryDirectory(prefix="nmsk-codegen-check-") as tmp:
            return check_model(model, functions, tmp, prefix, jacobians, n_samples, seed, flags, rtol)
    out = export_c(model, functions, directory, prefix, jacobians=jacobians, flags=flags)
    return check_export(out, model, n_samples, seed, rtol)
