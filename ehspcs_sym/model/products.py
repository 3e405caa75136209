"""Products of two symbols built without sympy's general flattening, exactly as ``*`` builds them.

A model of N lumps has about 3N linear laws ``q/C``, ``p/I``, ``R*f(R)`` (and
N inverses ``e(R)/R``): each a product of one element's own variable and a
parameter or its reciprocal.  sympy's ``Mul`` runs its general flattening for
each (gathering powers, combining numbers, distributing), about 40 us a law.
For two factors that are each a symbol or the reciprocal of a symbol, with
different symbols, the flattening does nothing but put them in sympy's
canonical order (``_mulsort``), so :func:`symbol_product` does that directly:
the same arguments in the same order, the same object up to sympy's cache
(equal, same hash, same ``srepr``).  Anything else goes through ``*``.
"""

from __future__ import annotations

import sympy

try:  # sympy's own ordering of a product's factors; without it (another sympy), every product is sympy's
    from sympy.core.mul import _mulsort
except ImportError:  # pragma: no cover - depends on the installed sympy
    _mulsort = None


def _simple_base(factor: sympy.Expr) -> sympy.Symbol | None:
    """The symbol of a factor that is a commutative symbol ``s`` or ``s**-1``; None for anything else."""
    if factor.is_Symbol:
        return factor if factor.is_commutative else None
    if factor.is_Pow and factor.exp is sympy.S.NegativeOne and factor.base.is_Symbol and factor.base.is_commutative:
        return factor.base
    return None


def symbol_product(left: sympy.Expr, right: sympy.Expr) -> sympy.Expr:
    """``left * right``, built directly when both are a symbol or a symbol's reciprocal, on different symbols."""
    if _mulsort is not None:
        first, second = _simple_base(left), _simple_base(right)
        if first is not None and second is not None and first.name != second.name:  # a shared name: sympy's way
            factors = [left, right]
            _mulsort(factors)
            return sympy.Mul._exec_constructor_postprocessors(sympy.Mul._from_args(factors, True))
    return left * right
