"""sympy's ``lambdify`` without the docstring it writes for every function it makes, printing sums in their own order.

``sympy.lambdify`` prints the expression twice: once as the code it
compiles, and once with ``str(expr)`` for the docstring of the function it
returns (cut to one line of 75 characters), unless ``docstring_limit`` says
the expression is too large for one.  The second print is pure overhead:
nothing here reads a lambdified function's ``__doc__``.  Over a report's 39
lambdify calls (steady-state equations and their Jacobian, state-space
entries, stage powers, the stored-energy checks) it was 0.05-0.08 s of the
0.25 s they take.  :func:`lambdified` passes ``docstring_limit=0`` (sympy
1.13 and later): the same generated code, the same function, a docstring
that says the expression was left out.

The code printer is lambdify's own for the module (``NumPyPrinter``,
``MpmathPrinter``, ``PythonCodePrinter`` for ``math``) with its settings and
``order="none"``: the terms of a sum are printed in the order sympy keeps
them (its canonical argument order, the same in every run), not sorted again
into the printing order of polynomials, which was about half of the printing
(0.059 -> 0.031 s for the rig's steady-state equations).  The functions
compute the same sums; only the order in which their terms are added, and so
their rounding, differs from sympy's default print.

Where every argument is a symbol named by a Python identifier (or a list of
such, as ``[states, parameters]``), the function is written here
(:func:`_written`) as lambdify writes it: the same printer, the same
``return`` line, the same names; only the names of the list arguments differ
(``_arguments_0`` for lambdify's ``_Dummy_38``).  lambdify first sorts the
arguments (``sympy.ordered``, to name its dummies in a fixed order), which no
function here needs: with 60 arguments (the rig's states, inputs and
parameters) that sort was 2.5 ms of every call, 0.15 s of a report's 70.
Any other argument (a ``Dummy``, a name that is not an identifier, an
expression) and any expression holding ``Subs`` go through lambdify itself.
"""

from __future__ import annotations

import keyword
import linecache
import weakref
from collections.abc import Callable
from itertools import count

import sympy

__all__ = ["lambdified"]

_SOURCES = count()
"""Numbers the files of the functions written here (``<lambdified-N>``), as lambdify numbers its own."""


def _printer(modules: str):
    """lambdify's printer for ``modules`` (one of ``numpy``, ``mpmath``, ``math``), sums in sympy's own order."""
    if modules == "numpy":
        from sympy.printing.numpy import NumPyPrinter as Printer
    elif modules == "mpmath":
        from sympy.printing.pycode import MpmathPrinter as Printer
    elif modules == "math":
        from sympy.printing.pycode import PythonCodePrinter as Printer
    else:
        raise ValueError(f"lambdified: no printer for modules {modules!r}")
    return Printer({"fully_qualified_modules": False, "inline": True, "allow_unknown_functions": True,
                    "user_functions": {}, "order": "none"})


def lambdified(arguments, expression, modules: str) -> Callable:
    """``sympy.lambdify(arguments, expression, modules)``, the same function, without printing ``expression``
    a second time for its docstring, with the terms of each sum in sympy's own order, and (for arguments that
    are plain symbols) without sorting the arguments first."""
    names = _argument_names(arguments)
    if names is None or _has_subs(expression) or not _LAMBDIFY_PARTS:
        return sympy.lambdify(arguments, expression, modules, docstring_limit=0, printer=_printer(modules))
    return _written(names, expression, modules)


def _lambdify_parts() -> bool:
    """Whether the installed sympy has the three helpers of lambdify that :func:`_written` calls (private to
    sympy: another version may not, and then every function goes through lambdify itself)."""
    import importlib

    module = importlib.import_module("sympy.utilities.lambdify")  # the module (sympy.utilities.lambdify is also the function)
    return all(hasattr(module, name) for name in ("_get_namespace", "_imp_namespace", "_recursive_to_string"))


_LAMBDIFY_PARTS = _lambdify_parts()


def _argument_names(arguments) -> list | None:
    """The names of ``arguments`` (a list of symbols, or of lists of them, one level), or None where lambdify
    would rename one (a ``Dummy``, a name that is not a Python identifier) or it is anything else."""
    if not isinstance(arguments, (list, tuple)):
        return None
    names = []
    for argument in arguments:
        if isinstance(argument, (list, tuple)):
            inner = [_plain_name(symbol) for symbol in argument]
            if any(name is None for name in inner):
                return None
            names.append(inner)
        else:
            name = _plain_name(argument)
            if name is None:
                return None
            names.append(name)
    return names


def _plain_name(symbol) -> str | None:
    """The symbol's name where lambdify takes it as it is (a ``Symbol``, not a ``Dummy``, named by an identifier)."""
    if type(symbol) is not sympy.Symbol:
        return None
    name = symbol.name
    return name if name.isidentifier() and not keyword.iskeyword(name) else None


def _has_subs(expression) -> bool:
    """Whether ``expression`` (an expression, or a list or tuple of them, nested) holds ``Subs``, which lambdify
    computes in lines of its own."""
    if isinstance(expression, (list, tuple)):
        return any(_has_subs(item) for item in expression)
    return hasattr(expression, "has") and expression.has(sympy.Subs)


def _written(names: list, expression, modules: str) -> Callable:
    """The function lambdify makes of ``expression`` for arguments named ``names``: its namespace (the module's,
    the ``_imp_`` implementations the expression uses, its free symbols for a single expression, the printer's
    imports) and its code, a list argument unpacked into its names."""
    from sympy.utilities.lambdify import _get_namespace, _imp_namespace, _recursive_to_string

    printer = _printer(modules)
    namespace = dict(_get_namespace(modules))
    namespace.update(_imp_namespace(expression))
    if hasattr(expression, "atoms"):
        namespace.update({str(symbol): symbol for symbol in expression.atoms(sympy.Symbol)})
    taken = {name for item in names for name in (item if isinstance(item, list) else [item])}
    parameters, unpacking = [], []
    for k, item in enumerate(names):
        if isinstance(item, list):
            parameter = next(f"_arguments_{k}{'_' * n}" for n in count() if f"_arguments_{k}{'_' * n}" not in taken)
            parameters.append(parameter)
            unpacking.append(f"    [{', '.join(item)}] = {parameter}")
        else:
            parameters.append(item)
    returned = _recursive_to_string(printer.doprint, expression)
    if "\n" in returned:
        returned = f"({returned})"
    source = "\n".join([f"def _lambdifygenerated({', '.join(parameters)}):", *unpacking, f"    return {returned}"]) + "\n"
    for module, keys in (getattr(printer, "module_imports", None) or {}).items():
        for key in keys:
            if key not in namespace:
                try:
                    exec(f"from {module} import {key}", {}, namespace)
                except ImportError:
                    exec(f"{key} = {module}.{key}", {}, namespace)
    namespace.update({"builtins": __import__("builtins"), "range": range})
    filename = f"<lambdified-{next(_SOURCES)}>"
    local: dict = {}
    exec(compile(source, filename, "exec"), namespace, local)
    linecache.cache[filename] = (len(source), None, source.splitlines(True), filename)  # inspect.getsource reads it
    function = local["_lambdifygenerated"]
    weakref.finalize(function, linecache.cache.pop, filename, None)
    return function
