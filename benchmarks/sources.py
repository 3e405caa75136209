"""A benchmark's child process on a chosen copy of the sources (``--before SRC``)."""

PREAMBLE = (
    "import os, sys",
    # the editable install's finder would map ehspcs_sym to this worktree whatever sys.path says
    "sys.meta_path[:] = [f for f in sys.meta_path if not type(f).__module__.startswith('__editable__')]",
    "sys.path.insert(0, sys.argv[1])",
    "for variable in ('OPENBLAS_NUM_THREADS', 'OMP_NUM_THREADS', 'MKL_NUM_THREADS'): os.environ.setdefault(variable, '1')",
)
"""The first lines of a ``python -c`` script whose first argument is the folder holding the ``ehspcs_sym`` to import."""
