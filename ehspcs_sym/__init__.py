"""ehspcs_sym: a symbolic bond-graph compiler for electro-hydraulic servo pump control systems.

The pipeline, one stage per module::

    model file --model.format--> BondGraph --causality--> CausalGraph
      --equations--> SymbolicSystem --statespace--> StateSpace

:func:`compile_model` chains the stages; :func:`linearise` gives the
matrices; :func:`to_control` exports them to python-control; ``sweep`` runs
parameter sweeps.  They are imported on first use, so ``import ehspcs_sym``
(and the CLI's ``--help``) stays fast.
"""

__version__ = "0.1.0"

__all__ = ["compile_model", "linearise", "sweep", "to_control", "__version__"]

_PUBLIC = {
    "compile_model": "ehspcs_sym.pipeline",
    "linearise": "ehspcs_sym.statespace",
    "to_control": "ehspcs_sym.analysis.pycontrol",
}


def __getattr__(name: str):
    """The public functions, imported on first use; ``ehspcs_sym.sweep(model, scenario, grid=..., ...)``:
    the sweep package, imported on first use, is callable."""
    import importlib

    if name in _PUBLIC:
        return getattr(importlib.import_module(_PUBLIC[name]), name)
    if name == "sweep":
        return importlib.import_module("ehspcs_sym.sweep")
    raise AttributeError(f"module 'ehspcs_sym' has no attribute {name!r}")


def __dir__():
    return sorted(list(globals()) + list(_PUBLIC) + ["sweep"])
