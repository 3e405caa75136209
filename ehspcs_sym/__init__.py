"""ehspcs_sym: a symbolic bond-graph compiler for electro-hydraulic servo pump control systems.

The pipeline, one stage per module::

    model file --model.format--> BondGraph --causality--> CausalGraph
      --equations--> SymbolicSystem --statespace--> StateSpace

:func:`ehspcs_sym.pipeline.compile_model` chains the stages.
"""

__version__ = "0.1.0"


def __getattr__(name: str):
    """``ehspcs_sym.sweep(model, scenario, grid=..., ...)``: the sweep package, imported on first use, is callable."""
    if name == "sweep":
        import importlib

        return importlib.import_module("ehspcs_sym.sweep")
    raise AttributeError(f"module 'ehspcs_sym' has no attribute {name!r}")
