"""The report's imports without numpy's tools that nothing on its path uses.

scipy (1.15 and later) builds its array-API namespace for numpy
(``scipy._lib.array_api_compat.numpy``) by copying every public name of
numpy, ``from numpy import *`` and then ``dir(numpy)``.  Both ask numpy for
its lazily loaded submodules too, so ``import scipy.linalg`` loads
``numpy.f2py`` (the Fortran wrapper generator, which imports
charset_normalizer where that is installed) and ``numpy.testing`` (which
imports unittest): 0.06-0.12 s of CPU in the report's caller before its
rig worker can be forked, for modules the report never calls.  scipy's
namespace uses ``testing`` only for CuPy and PyTorch arrays (numpy's are
checked with ``numpy.testing`` itself) and ``f2py`` nowhere.

sympy's ``lambdify(..., "numpy")`` does the same: its first call in a
process fills the numpy namespace of every lambdified function with ``from
numpy import *``, which loads both tools (about 0.05 s of CPU in the
report's caller and 0.1 s in its rig worker, where the rig's first lambdify
is).  No lambdified expression names either, so the report runs inside the
block too (:func:`ehspcs_sym.report.result_cache._compute`; the rig's
worker, forked inside it, inherits the shortened lists).

:func:`without_numpy_tools` leaves those two names out of ``numpy.__all__``
and ``dir(numpy)`` while its block imports, and puts both back as they were
when it ends: ``numpy.f2py`` and ``numpy.testing`` still load on first use
afterwards.  Where they are already loaded, or scipy is, nothing changes.
"""

from __future__ import annotations

import sys
from collections.abc import Iterator
from contextlib import contextmanager

TOOLS = ("f2py", "testing")
"""numpy's lazily loaded submodules left out while the block imports."""


@contextmanager
def without_numpy_tools() -> Iterator[None]:
    """Inside the block numpy lists neither ``f2py`` nor ``testing`` in ``__all__`` or ``dir()`` (unless one is
    already loaded); both lists are restored however the block ends."""
    import numpy

    skipped = {name for name in TOOLS if f"numpy.{name}" not in sys.modules}
    names = getattr(numpy, "__all__", None)
    listing = numpy.__dict__.get("__dir__")
    if not skipped or not isinstance(names, list) or listing is None:
        yield
        return
    numpy.__all__ = [name for name in names if name not in skipped]
    numpy.__dir__ = lambda: [name for name in listing() if name not in skipped]
    try:
        yield
    finally:
        numpy.__all__ = names
        numpy.__dir__ = listing


@contextmanager
def without_property_tables() -> Iterator[None]:
    """matplotlib imported inside the block without the property tables of its docstrings.

    Every :class:`matplotlib.artist.Artist` subclass defined at import gets a
    ``set()`` whose docstring lists all its properties
    (``matplotlib.artist.kwdoc``, which inspects every setter of the class and
    formats a table), and ``%(Line2D:kwdoc)s``-style substitutions fill others
    the same way: about 0.09 s of the 0.44 s a drawing process spends
    importing matplotlib and making its figures, for text nothing reads
    there.  Inside the block ``kwdoc`` returns an empty table; the signatures
    of ``set()`` and everything that draws are unchanged, and ``kwdoc`` is
    put back when the block ends.  Where matplotlib's artists are already
    imported, nothing changes.  For processes that only draw (the report's).
    """
    if "matplotlib.lines" in sys.modules:  # the artists are defined: nothing left to save
        yield
        return
    import matplotlib.artist as artist

    kwdoc = getattr(artist, "kwdoc", None)
    if kwdoc is None:  # another matplotlib than the one this was measured on: import it as it is
        yield
        return
    artist.kwdoc = lambda artists: ""
    try:
        yield
    finally:
        artist.kwdoc = kwdoc
