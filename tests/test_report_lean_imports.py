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
