"""The report's imports leave numpy's f2py and testing unloaded (``ehspcs_sym/report/lean_imports.py``).

Each case is a new interpreter (what is loaded depends on the whole process).
Oracles: ``sys.modules`` (whether numpy's tools were loaded), numpy's own
``__all__`` and ``dir()`` before and after the block, and scipy's matrix
exponential against the closed form of a rotation's.
"""

from __future__ import annotations

import subprocess
import sys
import textwrap

SCRIPT = """
import sys
import numpy
before_all, before_dir = list(numpy.__all__), dir(numpy)
from ehspcs_sym.report.lean_imports import without_numpy_tools
with without_numpy_tools():
    inside = ("f2py" in numpy.__all__, "testing" in numpy.__all__, "f2py" in dir(numpy), "testing" in dir(numpy))
    import scipy.linalg
loaded = [name for name in ("numpy.f2py", "numpy.testing") if name in sys.modules]
restored = numpy.__all__ == before_all and dir(numpy) == before_dir
rotation = scipy.linalg.expm(numpy.array([[0.0, -1.0], [1.0, 0.0]]))
exact = numpy.array([[numpy.cos(1.0), -numpy.sin(1.0)], [numpy.sin(1.0), numpy.cos(1.0)]])
numpy.testing.assert_allclose(rotation, exact, rtol=1e-14, atol=1e-15)  # still loads on first use
print(inside, loaded, restored, "numpy.testing" in sys.modules)
"""


def _run(script: str) -> str:
    done = subprocess.run([sys.executable, "-c", textwrap.dedent(script)], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    return done.stdout.strip()


def test_scipy_is_imported_without_numpys_tools_and_numpy_is_restored():
    assert _run(SCRIPT) == "(False, False, False, False) [] True True"


def test_without_the_block_scipy_loads_them():
    """The oracle that the block is what keeps them out: the same import without it loads both."""
    plain = "import sys, scipy.linalg\nprint([n for n in ('numpy.f2py', 'numpy.testing') if n in sys.modules])"
    assert _run(plain) == "['numpy.f2py', 'numpy.testing']"


def test_a_tool_already_loaded_is_left_listed():
    script = """
    import numpy, numpy.testing
    from ehspcs_sym.report.lean_imports import without_numpy_tools
    with without_numpy_tools():
        print("testing" in numpy.__all__, "f2py" in numpy.__all__)
    """
    assert _run(script) == "True False"


def test_nothing_else_on_the_reports_import_path_loads_them():
    """The report's modules imported as ``result_cache._compute`` imports them: neither tool is loaded."""
    script = """
    import sys
    from ehspcs_sym.report.lean_imports import without_numpy_tools
    with without_numpy_tools():
        import ehspcs_sym.report.report
    print([n for n in ("numpy.f2py", "numpy.testing", "scipy.linalg") if n in sys.modules])
    """
    assert _run(script) == "['scipy.linalg']"


def test_the_reports_lambdify_calls_load_neither_tool():
    """``result_cache._compute`` runs the report inside the block, not only its imports: sympy's lambdify fills
    its numpy namespace with ``from numpy import *`` at its first call in a process, which would load both tools
    there (0.05-0.1 s of CPU in the caller and again in the rig's worker).  The report itself is replaced by a
    lambdify of the kind it makes; without the block around it the same script loads both."""
    script = """
    import sys
    from ehspcs_sym.report.lean_imports import without_numpy_tools
    with without_numpy_tools():
        import ehspcs_sym.report.report as report
    import ehspcs_sym.report.parallel as parallel
    import ehspcs_sym.report.result_cache as result_cache
    import sympy

    def lambdified(drawer):
        x = sympy.Symbol("x")
        return {"value": float(sympy.lambdify([x], sympy.sqrt(x) + x**2, "numpy")(4.0))}

    parallel.parallel_pays = lambda: False
    report.report_files = lambdified
    files = result_cache._compute()
    print(files["value"], [n for n in ("numpy.f2py", "numpy.testing") if n in sys.modules])
    """
    assert _run(script) == "18.0 []"


def test_the_reports_imports_leave_casadi_and_jinja2_to_the_work_that_needs_them():
    """CasADi (the fit's IPOPT, after the rig's worker is forked; the worker never fits) and jinja2 (rendering a
    library the cache lacks) are not imported with the report: 0.04-0.05 s of the caller's serial start before
    the fork.  The fit still finds CasADi when it runs (its functions import it)."""
    script = """
    import sys
    from ehspcs_sym.report.lean_imports import without_numpy_tools
    with without_numpy_tools():
        import ehspcs_sym.report.report
    before = [n for n in ("casadi", "jinja2", "sympy") if n in sys.modules]
    from ehspcs_sym.analysis.fit import steady_holds
    from ehspcs_sym.pipeline import compile_model
    holds = steady_holds(compile_model(None), [70e3])
    print(before, "casadi" in sys.modules, sorted(holds.powers[70e3]) == sorted(compile_model(None).stage_names))
    """
    assert _run(script) == "['sympy'] True True"


PROPERTY_TABLES = """
import sys, hashlib
import numpy as np
{prefix}
from ehspcs_sym.report.figures import EnergyPlot
import matplotlib.artist as artist, matplotlib.lines as lines
t = np.linspace(0.0, 2.0, 401)
plot = EnergyPlot(t, (("electric input", np.sin(t)), ("pump", np.cos(t))), (("electric_input", 100.0), ("pump", 40.0)),
                  (90.0, 35.0), "a run")
table = "Properties:" in (lines.Line2D.set.__doc__ or "")
print(hashlib.sha256(plot.png()).hexdigest(), table, artist.kwdoc(lines.Line2D).count("linewidth") > 0)
"""


def test_matplotlib_imported_without_property_tables_draws_the_same_bytes():
    """Inside ``without_property_tables`` the artists' ``set()`` docstrings lack their property tables (what
    the block saves), ``kwdoc`` works again after it, and a figure drawn there has the bytes of one drawn in a
    process that imported matplotlib as usual."""
    usual = _run(PROPERTY_TABLES.format(prefix=""))
    lean = _run(PROPERTY_TABLES.format(prefix=(
        "from ehspcs_sym.report.lean_imports import without_property_tables\n"
        "with without_property_tables():\n"
        "    import matplotlib.figure, matplotlib.backends.backend_agg, matplotlib.lines")))
    digest, table, restored = usual.split()
    assert (table, restored) == ("True", "True")  # the oracle: as matplotlib imports itself, the table is there
    assert lean.split() == [digest, "False", "True"]


def test_the_reports_drawer_imports_matplotlib_without_property_tables():
    """``result_cache._compute`` hands the drawer :func:`~ehspcs_sym.report.figures.drawing_painter`: its
    process imports matplotlib inside the block (the caller here, the worker off)."""
    script = """
    import ehspcs_sym.report.parallel as parallel
    import ehspcs_sym.report.result_cache as result_cache
    import ehspcs_sym.report.report as report
    from ehspcs_sym.report.figures import EnergyPlot
    import numpy as np

    def one_figure(drawer):
        t = np.linspace(0.0, 1.0, 101)
        drawer.submit("a.png", EnergyPlot(t, (("electric input", t),), (("electric_input", 100.0),), None, "a run"))
        return drawer.results()

    parallel.parallel_pays = lambda: False
    report.report_files = one_figure
    files = result_cache._compute()
    import matplotlib.lines as lines
    print(sorted(files), "Properties:" in (lines.Line2D.set.__doc__ or ""))
    """
    assert _run(script) == "['a.png'] False"
