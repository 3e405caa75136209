"""The end of the ``ehspcs-gen`` process: what an exit must do is done, the heap's teardown is skipped.

Each case is a new interpreter running a small script.  Oracles: the files
and streams the script wrote (an ``atexit`` handler's file, a file object
left open with its data still buffered, unflushed standard output and
error), its exit status, and a marker written by an object's ``__del__``
at the heap's teardown, which appears only when the interpreter's own exit
ran (the fallback while a thread must be joined).
"""

from __future__ import annotations

import subprocess
import sys
import textwrap
from pathlib import Path

SCRIPT = """
import atexit, sys, threading, time
from pathlib import Path
from ehspcs_sym.process_end import end_process

folder = Path(sys.argv[1])

class Teardown:
    def __del__(self):
        (folder / "teardown").write_text("ran")

kept = Teardown()  # freed only when the interpreter tears the heap down
atexit.register(lambda: (folder / "handler").write_text("ran"))
leaked = open(folder / "leaked.txt", "w")  # never closed: its buffer must still reach the file
leaked.write("buffered line\\n")
sys.stdout.write("out without newline")
sys.stderr.write("err without newline")

def late(name, seconds):
    time.sleep(seconds)
    (folder / name).write_text("done")

THREAD
end_process(3)
"""


def _run(tmp_path: Path, thread: str = "") -> subprocess.CompletedProcess:
    script = textwrap.dedent(SCRIPT).replace("THREAD", thread)
    return subprocess.run([sys.executable, "-c", script, str(tmp_path)], capture_output=True, text=True, timeout=60)


def _wrote(tmp_path: Path, done: subprocess.CompletedProcess) -> None:
    assert done.returncode == 3
    assert done.stdout == "out without newline" and done.stderr == "err without newline"
    assert (tmp_path / "handler").read_text() == "ran"
    assert (tmp_path / "leaked.txt").read_text() == "buffered line\n"


def test_the_exit_runs_the_handlers_flushes_every_writer_and_skips_the_teardown(tmp_path):
    done = _run(tmp_path)
    _wrote(tmp_path, done)
    assert not (tmp_path / "teardown").exists()


def test_a_daemon_thread_does_not_hold_the_exit(tmp_path):
    """A daemon thread is stopped by any exit (the interpreter's own never joins it): the fast end is taken."""
    done = _run(tmp_path, "threading.Thread(target=late, args=('daemon', 30), daemon=True).start()")
    _wrote(tmp_path, done)
    assert not (tmp_path / "teardown").exists() and not (tmp_path / "daemon").exists()


def test_a_thread_to_join_leaves_the_exit_to_the_interpreter(tmp_path):
    """A non-daemon thread still running is joined, as the interpreter does: its file is written, and the heap
    is torn down as usual."""
    done = _run(tmp_path, "threading.Thread(target=late, args=('worker', 0.3)).start()")
    _wrote(tmp_path, done)
    assert (tmp_path / "worker").read_text() == "done"
    assert (tmp_path / "teardown").read_text() == "ran"


CHECKS = """
import abc, io, sys
import numpy, sympy  # a heap of some hundreds of types
from ehspcs_sym.process_end import _flush_writers

class Virtual:  # a writer registered with io.IOBase, not derived from it: flushed as before
    closed = False
    def __init__(self): self.flushed = False
    def writable(self): return True
    def flush(self): self.flushed = True
io.IOBase.register(Virtual)
virtual = Virtual()
asked = []
check = abc.ABCMeta.__subclasscheck__
def counted(cls, sub):
    if cls is io.IOBase:
        asked.append(sub)
    return check(cls, sub)
abc.ABCMeta.__subclasscheck__ = counted
_flush_writers()
abc.ABCMeta.__subclasscheck__ = check
print(virtual.flushed, len(asked) < 20, len({type(o) for o in __import__('gc').get_objects()}) > 200)
"""


def test_only_types_with_a_writers_methods_are_asked_the_abstract_class_check():
    """io.IOBase's check (its registry and subclasses walked for each new type) is asked only of types that
    have ``closed``, ``writable`` and ``flush``, not of every type on the heap; a registered writer is still
    flushed."""
    done = subprocess.run([sys.executable, "-c", CHECKS], capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "True True True"
