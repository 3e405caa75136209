"""Compile the generated C library and call it from Python (ctypes).

The shared library is built with the system C compiler (``$CC``, else
``cc``; ``CC`` may carry arguments, split as a shell would) into the
compiled-library cache (``$EHSPCS_CACHE``, else ``$XDG_CACHE_HOME/ehspcs_sym`` or ``~/.cache/ehspcs_sym``),
whose trust rules are in :mod:`ehspcs_sym.codegen.cache`: a private folder,
no links followed, every library checked against its SHA-256 and its key
before it is loaded.  The key is compiled into the library
(``const char <prefix>_library_key[]``, :func:`library_sources`) and read
back after loading, before any call, so a library is used only for the key
it was built for; a cached entry that fails this check (a damaged or planted
file that carries the key's text elsewhere in its bytes) is unloaded, removed
from the cache and built again, with one warning (:func:`build_library`).

Parameter values are run-time data: the cache key (:func:`library_key`)
covers the model's structure (the bond graph with symbolic parameters, its
values left out), the generator's sources, the compiler and its flags, and
never a value.  The cached library is rendered with every default set to
zero, and :class:`CompiledModel` pushes the values of the system it is
given into its parameter struct before any call, so a run gives the same
numbers whichever run filled the cache.
"""

from __future__ import annotations

import contextlib
import ctypes
import dataclasses
import enum
import hashlib
import logging
import math
import os
import shlex
import shutil
import subprocess
import tempfile
from collections.abc import Mapping
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import sympy

import ehspcs_sym
from ehspcs_sym.codegen.cache import IDENTITY_TAG, cache_folder, cached_entry, evict, library_identity
from ehspcs_sym.codegen.c_functions import DENSE_LIMIT, DERIVED_MEMBER
from ehspcs_sym.codegen.c_library import CLibraryOptions, render_library
from ehspcs_sym.codegen.digest import generator_digest
from ehspcs_sym.codegen.log_block import log_block
from ehspcs_sym.codegen.parameter_rules import invalid_parameter_message
from ehspcs_sym.codegen.runtime import STEP_STATUS
from ehspcs_sym.equations import SymbolicSystem
from ehspcs_sym.errors import CodegenError
from ehspcs_sym.graph import BondGraph, Parameter
from ehspcs_sym.power_balance import power_count

CFLAGS = ("-O2", "-std=c99", "-fPIC", "-shared", "-pedantic-errors", "-Werror=overflow")
"""Compiler flags of every build.  ``-pedantic-errors`` makes gcc's 'integer constant is too large
for its type' (which no ``-W`` option names, and which truncates the constant) an error, and
``-Werror=overflow`` a floating constant beyond a double or an overflowing constant expression:
a number the printer got wrong fails the build instead of giving silently wrong results."""
_DOUBLES = ctypes.c_void_p  # addresses of contiguous float64 numpy arrays
logger = logging.getLogger(__name__)


def cache_dir() -> Path:
    """The trusted cache folder (see :mod:`ehspcs_sym.codegen.cache`)."""
    return cache_folder()


class CompilerNotFound(CodegenError):
    """No usable C compiler (``$CC`` or ``cc``)."""


class LibraryKeyMismatch(CodegenError):
    """A loaded library whose ``<prefix>_library_key`` is not the key it was loaded for (it has been unloaded)."""


def compiler() -> list[str]:
    """The C compiler command: ``$CC`` split as a shell would (empty or unset: ``cc``).

    Raises
    ------
    CompilerNotFound
        When the command is not an executable on PATH (the message names ``$CC`` when it is set).
    """
    given = os.environ.get("CC", "").strip()
    text = given or "cc"
    try:
        command = shlex.split(text)
    except ValueError as exc:
        raise CompilerNotFound(f"CC={text!r} cannot be split as a shell would: {exc}") from None
    if not command or shutil.which(command[0]) is None:
        if not given:
            raise CompilerNotFound("needs a C compiler: install gcc or set CC")
        missing = "" if command == [given] else f" {command[0] if command else 'nothing'}"
        why = "not an executable file" if command and os.sep in command[0] and os.path.exists(command[0]) else "not found"
        raise CompilerNotFound(f"{_named(given)}:{missing} {why}; install gcc or set CC to a C compiler")
    return command


def _named(given: str) -> str:
    """``CC=<value>`` as a shell would write it, shortened to a line (``$CC`` as the user set it)."""
    text = shlex.quote(given)
    return f"CC={text if len(text) <= 120 else text[:117] + '...'}"


def _compiler_name(command: list[str]) -> str:
    """The compiler as the user chose it: ``CC=<value>`` when ``$CC`` is set, else its command (``cc``)."""
    given = os.environ.get("CC", "").strip()
    return _named(given) if given else command[0]


def compiler_identity(command: list[str]) -> str:
    """The compiler as it enters the cache key: its resolved executable (path, size, mtime) and arguments."""
    executable = os.path.realpath(shutil.which(command[0]) or command[0])
    try:
        status = os.stat(executable)
        stamp = f"{status.st_size}:{status.st_mtime_ns}"
    except OSError:
        stamp = "?"
    return "\0".join([executable, stamp, *command[1:]])


_VALUE_FIELDS = {(BondGraph, "source"), (BondGraph, "content_hash"), (Parameter, "value")}


def _canonical(value: object, out: list[str], texts: dict[sympy.Basic, str]) -> None:
    """Append an exact, value-free text form of ``value`` (a graph and what it holds) to ``out``
    (``texts``: the srepr of each sympy object met so far; a large model repeats a few thousand times)."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        out.append(type(value).__name__ + "(")
        for item in dataclasses.fields(value):
            if (type(value), item.name) not in _VALUE_FIELDS:
                out.append(item.name + "=")
                _canonical(getattr(value, item.name), out, texts)
        out.append(")")
    elif isinstance(value, sympy.Basic):
        text = texts.get(value)
        if text is None:
            text = texts[value] = sympy.srepr(value)
        out.append(text)
    elif isinstance(value, enum.Enum):
        out.append(f"{type(value).__name__}.{value.name}")
    elif isinstance(value, (tuple, list)):
        out.append("[")
        for item in value:
            _canonical(item, out, texts)
            out.append(",")
        out.append("]")
    elif isinstance(value, dict):
        out.append("{")
        for key in sorted(value, key=repr):
            out.append(repr(key) + ":")
            _canonical(value[key], out, texts)
        out.append("}")
    elif value is None or isinstance(value, (str, int, float, bool)):
        out.append(repr(value))
    else:
        raise CodegenError(f"cannot key the library cache by a {type(value).__name__}")


def structure_digest(graph: BondGraph) -> str:
    """sha256 of the bond graph with symbolic parameters: everything but the values (and the file name)."""
    parts: list[str] = []
    _canonical(graph, parts, {})
    return hashlib.sha256("".join(parts).encode()).hexdigest()


def library_key(system: SymbolicSystem, prefix: str, structure: str | None = None) -> str:
    """The cache key of a compiled library: structure, prefix, generator, compiler and flags; never a value
    (``structure``: the graph's :func:`structure_digest` where the caller has it, else computed here)."""
    digest = hashlib.sha256(b"ehspcs-library-cache/1\0")
    structure = structure if structure is not None else structure_digest(system.graph)
    for part in (structure, prefix, generator_digest(), compiler_identity(compiler()), " ".join(CFLAGS)):
        digest.update(part.encode() + b"\0")
    return digest.hexdigest()


def compile_shared(sources: Mapping[str, str], target: Path, extra_flags: tuple[str, ...] = ()) -> Path:
    """Write ``sources`` to a scratch directory and compile the ``.c`` files into ``target``.

    Raises
    ------
    CodegenError
        With the compiler's first error line.
    """
    target.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as scratch:
        for name, text in sources.items():
            (Path(scratch) / name).write_text(text)
        c_files = [str(Path(scratch) / n) for n in sources if n.endswith(".c")]
        built = Path(scratch) / target.name
        if len(c_files) > PARALLEL_UNITS:  # a large model: its units compiled in parallel, then linked
            objects = [f"{c}.o" for c in c_files]
            with ThreadPoolExecutor(os.cpu_count() or 1) as pool:
                for result in pool.map(_run_compiler, ([*compiler(), *CFLAGS, *extra_flags, "-I", scratch, "-c", c, "-o", o]
                                                       for c, o in zip(c_files, objects))):
                    _compiler_succeeded(result, scratch)
            c_files = objects
        _compiler_succeeded(_run_compiler([*compiler(), *CFLAGS, *extra_flags, "-I", scratch, *c_files, "-o", str(built), "-lm"]), scratch)
        if built.is_symlink() or not built.is_file() or built.stat().st_size == 0:
            raise CodegenError(f"the C compiler ({compiler()[0]}) exited 0 but wrote no library")
        staged = target.with_name(f".{target.name}.{os.getpid()}")
        shutil.copyfile(built, staged)
        os.replace(staged, target)
    return target


PARALLEL_UNITS = 8
"""Above this many translation units (a large model's ``<prefix>_part<k>.c``), each is compiled on its own, in parallel."""


def _run_compiler(command: list[str]) -> subprocess.CompletedProcess:
    try:
        return subprocess.run(command, capture_output=True, text=True)
    except OSError as exc:
        raise CompilerNotFound(f"{_compiler_name(command)}: cannot run {command[0]} ({exc.strerror or exc}); "
                               f"install gcc or set CC to a C compiler") from None


def _compiler_succeeded(result: subprocess.CompletedProcess, scratch: str) -> None:
    """Raise with the compiler's first error line (file names relative to the scratch folder), or, when it
    printed nothing, its exit code."""
    if result.returncode != 0:
        printed = [line.strip() for line in (result.stderr + "\n" + result.stdout).replace(scratch + os.sep, "").splitlines()]
        printed = [line for line in printed if line]
        first = next((line for line in printed if "error" in line), printed[0] if printed else None)
        if first is not None:
            raise CodegenError(f"C compiler failed: {first[:300]}")
        code = result.returncode
        ended = f"was killed by signal {-code}" if code < 0 else f"exited with code {code}"
        raise CodegenError(f"C compiler failed: {_compiler_name(result.args)} {ended} and printed nothing")


class CompiledModel:
    """The generated C library of one model, loaded with ctypes.

    Vectors are numpy arrays in the order of ``inspect --json``.  The
    parameter struct holds the values of ``system`` (its file defaults with
    any ``--set`` or fitted values), pushed in when the library is loaded;
    :meth:`set_parameters` changes them.  The library's own defaults are never
    used.
    """

    def __init__(self, system: SymbolicSystem, library: Path, prefix: str, key: str | None = None):
        """``key``: the cache key the library was built for (:func:`library_key`); given, the library's
        ``<prefix>_library_key`` must name it, checked before any call."""
        self.system = system
        self.prefix = prefix
        self.path = library
        self.key = key
        try:
            self._lib = ctypes.CDLL(str(library))
        except OSError as exc:
            raise CodegenError(f"{library}: cannot load the compiled library: {exc}") from None
        if key is not None:
            self._check_key(key)
        names = list(system.parameters) or ["unused_"]
        size = self._call("params_size", [], ctypes.c_size_t)()
        derived = size // ctypes.sizeof(ctypes.c_double) - len(names)
        if derived < 1 or size != (len(names) + derived) * ctypes.sizeof(ctypes.c_double):
            raise CodegenError(f"{library}: its parameter struct ({size} bytes) does not match the model's {len(names)} parameters")
        fields = [(n, ctypes.c_double) for n in names] + [(DERIVED_MEMBER, ctypes.c_double * derived)]
        self._Params = type(f"{prefix}_params", (ctypes.Structure,), {"_fields_": fields})
        self.params = self._Params()
        self._call("params_default", [ctypes.POINTER(self._Params)], None)(ctypes.byref(self.params))
        self._params_rule = self._call("params_rule", [ctypes.POINTER(self._Params)], ctypes.c_int)
        self._params_rule_text = self._call("params_rule_text", [ctypes.c_int], ctypes.c_char_p)
        self._params_update = self._call("params_update", [ctypes.POINTER(self._Params)], None)
        values = system.graph.parameter_values
        self.set_parameters(**{name: values[name] for name in system.parameters})
        self.nx, self.nu = len(system.states), len(system.inputs)
        self.ny, self.nbonds = len(system.outputs), len(system.graph.bonds)
        self.npowers = power_count(system)  # balance_powers' length
        self._workspace = None
        params = ctypes.POINTER(self._Params)
        dense = ("jacobian_x", "jacobian_u") if self.nx <= DENSE_LIMIT else ()
        self._functions = {
            name: self._call(name, [_DOUBLES, _DOUBLES, params, _DOUBLES], None)
            for name in ("rhs", "outputs", "jacobian_x_csc", "jacobian_u_csc", *dense,
                         "bond_effort", "bond_flow", "bond_power", "dissipation", "balance_powers")
        }
        self._patterns = {"x": self._pattern("x", self.nx), "u": self._pattern("u", self.nu)}
        self._functions["storage_energy"] = self._call("storage_energy", [_DOUBLES, params, _DOUBLES], None)
        self._stored_energy = self._call("stored_energy", [_DOUBLES, params], ctypes.c_double)
        self._step = self._call("step", [ctypes.c_void_p, params, _DOUBLES, _DOUBLES], ctypes.c_int)
        self._step_sample = self._call("step_sample", [ctypes.c_void_p, params, _DOUBLES, _DOUBLES], ctypes.c_long)
        self._step_error = self._call("step_error", [ctypes.c_void_p, params, _DOUBLES, _DOUBLES, _DOUBLES], ctypes.c_int)
        self._advance = self._call("advance", [ctypes.c_void_p, params, _DOUBLES, _DOUBLES], ctypes.c_long)
        self._advance_energy = self._call("advance_energy", [ctypes.c_void_p, params, _DOUBLES, _DOUBLES, _DOUBLES],
                                          ctypes.c_long)
        self._advance_halved = self._call("advance_halved", [ctypes.c_void_p, params, _DOUBLES, _DOUBLES, _DOUBLES],
                                          ctypes.c_long)
        self._step_law_sticks = self._call("step_law_sticks", [params, _DOUBLES, _DOUBLES, ctypes.c_double], ctypes.c_int)
        self._step_law_stick = self._call("step_law_stick", [ctypes.c_void_p, params, _DOUBLES, _DOUBLES, _DOUBLES,
                                                              ctypes.c_void_p], ctypes.c_int)
        self._rows = {name: self._call(f"{name}_rows", [ctypes.c_long, _DOUBLES, _DOUBLES, params, _DOUBLES], None)
                      for name in ("bond_effort", "bond_flow", "dissipation", "balance_powers")}
        self._rows["stored_energy"] = self._call("stored_energy_rows", [ctypes.c_long, _DOUBLES, params, _DOUBLES], None)
        self._loop_binding = None  # ctypes types and entry points of the closed loop, built on first use

    def _check_key(self, key: str) -> None:
        """Refuse a loaded library whose compiled-in key is not ``key``, and unload it (so that a library built
        again at the same path is loaded afresh, not found among the loaded ones by its name)."""
        symbol = f"{self.prefix}_{KEY_SYMBOL}"
        expected = (library_identity(key) + "\0").encode()
        try:
            found = (ctypes.c_char * len(expected)).in_dll(self._lib, symbol).raw
        except ValueError:  # no such symbol
            found = None
        if found == expected:
            return
        import _ctypes

        with contextlib.suppress(OSError):
            _ctypes.dlclose(self._lib._handle)
        self._lib = None
        other = found[len(IDENTITY_TAG):-1].decode("ascii", "replace") if found and found.startswith(IDENTITY_TAG.encode()) else ""
        if found is None:
            detail = f"it defines no {symbol}"
        elif len(other) == 64 and all(c in "0123456789abcdef" for c in other):
            detail = f"its {symbol} names the key {other[:32]}, of another build"
        else:
            detail = f"its {symbol} is not a library key"
        raise LibraryKeyMismatch(f"{self.path}: not the library of key {key[:32]} ({detail}); it is not used")

    def _pattern(self, name: str, columns: int) -> tuple[np.ndarray, np.ndarray]:
        """``(colptr, rowind)`` of the static CSC pattern of ``jacobian_<name>``, read from the library."""
        colptr = np.array((ctypes.c_int * (columns + 1)).in_dll(self._lib, f"{self.prefix}_jacobian_{name}_colptr"))
        nnz = int(colptr[-1])
        rowind = np.array((ctypes.c_int * max(nnz, 1)).in_dll(self._lib, f"{self.prefix}_jacobian_{name}_rowind"))
        return colptr, rowind[:nnz]

    def _call(self, name: str, argtypes, restype):
        function = getattr(self._lib, f"{self.prefix}_{name}")
        function.argtypes, function.restype = argtypes, restype
        return function

    def set_parameters(self, **values: float) -> None:
        """Write parameter values into the struct (the next call uses them).

        The library's ``<prefix>_params_rule`` vets the new struct, with every
        value of the call, first; when it refuses, the struct keeps all its
        previous values and the error names the values set and the rule that
        failed.

        Raises
        ------
        CodegenError
            For a name that is not a parameter of the model, a non-finite
            value, or a value ``<prefix>_params_check`` refuses.
        """
        known = {p.name for p in self.system.graph.parameters}
        candidate = self._Params.from_buffer_copy(self.params)
        for name, value in values.items():
            if name not in known:
                raise CodegenError(f"{name!r} is not a parameter of {self.system.graph.name}")
            if not math.isfinite(float(value)):
                raise CodegenError(f"parameter {name!r}: value {value!r} is not finite")
            if name in self.system.parameters:  # a parameter the equations do not use has no field
                setattr(candidate, name, float(value))
        rule = self._params_rule(ctypes.byref(candidate))
        if rule >= 0:  # the generated rules (see <prefix>.h); the struct keeps its previous values
            text = (self._params_rule_text(rule) or b"a rule of params_check").decode()
            raise CodegenError(invalid_parameter_message(self.system, rule, text, {n: float(v) for n, v in values.items()}))
        self._params_update(ctypes.byref(candidate))  # the derived coefficients of the new values
        ctypes.memmove(ctypes.byref(self.params), ctypes.byref(candidate), ctypes.sizeof(candidate))
        self._workspace = None

    @property
    def parameter_values(self) -> dict[str, float]:
        """The values in the parameter struct now."""
        return {name: getattr(self.params, name) for name in self.system.parameters}

    def _vector(self, name: str, size: int, x, u=None) -> np.ndarray:
        out = np.zeros(max(size, 1))
        args = [_array(x, self.nx)] + ([] if u is None else [_array(u, self.nu)])
        self._functions[name](*(a.ctypes.data for a in args), ctypes.byref(self.params), out.ctypes.data)
        return out[:size]

    def rhs(self, x, u) -> np.ndarray:
        return self._vector("rhs", self.nx, x, u)

    def outputs(self, x, u) -> np.ndarray:
        return self._vector("outputs", self.ny, x, u)

    def jacobian_x(self, x, u) -> np.ndarray:
        """df/dx, dense (models of at most DENSE_LIMIT states; else :meth:`jacobian_x_csc`)."""
        if "jacobian_x" not in self._functions:
            raise CodegenError(f"{self.system.graph.name} has {self.nx} states: no dense Jacobian above {DENSE_LIMIT}; use jacobian_x_csc")
        return self._vector("jacobian_x", self.nx * self.nx, x, u).reshape(self.nx, self.nx)

    def jacobian_u(self, x, u) -> np.ndarray:
        """df/du, dense (models of at most DENSE_LIMIT states; else :meth:`jacobian_u_csc`)."""
        if "jacobian_u" not in self._functions:
            raise CodegenError(f"{self.system.graph.name} has {self.nx} states: no dense Jacobian above {DENSE_LIMIT}; use jacobian_u_csc")
        return self._vector("jacobian_u", self.nx * self.nu, x, u).reshape(self.nx, self.nu)

    def _csc(self, name: str, x, u):
        from scipy.sparse import csc_matrix

        colptr, rowind = self._patterns[name]
        values = self._vector(f"jacobian_{name}_csc", len(rowind), x, u)
        return csc_matrix((values, rowind, colptr), shape=(self.nx, self.nx if name == "x" else self.nu))

    def jacobian_x_csc(self, x, u):
        """df/dx as a scipy.sparse CSC matrix on the library's static pattern."""
        return self._csc("x", x, u)

    def jacobian_u_csc(self, x, u):
        """df/du as a scipy.sparse CSC matrix on the library's static pattern."""
        return self._csc("u", x, u)

    def bond_effort(self, x, u) -> np.ndarray:
        return self._vector("bond_effort", self.nbonds, x, u)

    def bond_flow(self, x, u) -> np.ndarray:
        return self._vector("bond_flow", self.nbonds, x, u)

    def bond_power(self, x, u) -> np.ndarray:
        return self._vector("bond_power", self.nbonds, x, u)

    def storage_energy(self, x) -> np.ndarray:
        return self._vector("storage_energy", len(self.system.storages), x)

    def dissipation(self, x, u) -> np.ndarray:
        return self._vector("dissipation", len(self.system.resistors), x, u)

    def balance_powers(self, x, u) -> np.ndarray:
        return self._vector("balance_powers", self.npowers, x, u)

    def _over_rows(self, name: str, size: int, states, inputs=None) -> np.ndarray:
        """``name`` at every row of ``states`` (and ``inputs``), in one C call: an ``(n, size)`` array."""
        x = _matrix(states, self.nx)
        args = [x] + ([] if inputs is None else [_matrix(inputs, self.nu, len(x))])
        out = np.zeros((len(x), max(size, 1)))
        self._rows[name](len(x), *(a.ctypes.data for a in args), ctypes.byref(self.params), out.ctypes.data)
        return out[:, :size]

    def bond_effort_rows(self, states, inputs) -> np.ndarray:
        """:meth:`bond_effort` at every sample (rows of states and inputs), in one call."""
        return self._over_rows("bond_effort", self.nbonds, states, inputs)

    def bond_flow_rows(self, states, inputs) -> np.ndarray:
        """:meth:`bond_flow` at every sample, in one call."""
        return self._over_rows("bond_flow", self.nbonds, states, inputs)

    def dissipation_rows(self, states, inputs) -> np.ndarray:
        """:meth:`dissipation` at every sample, in one call."""
        return self._over_rows("dissipation", len(self.system.resistors), states, inputs)

    def balance_powers_rows(self, states, inputs) -> np.ndarray:
        """The powers of the energy balance (:func:`~ehspcs_sym.power_balance.balance_powers`) at every sample, in one call."""
        return self._over_rows("balance_powers", self.npowers, states, inputs)

    def stored_energy_rows(self, states) -> np.ndarray:
        """:meth:`stored_energy` at every row of states, in one call."""
        return self._over_rows("stored_energy", 1, states)[:, 0]

    def stored_energy(self, x) -> float:
        state = _array(x, self.nx)  # kept alive across the call
        return float(self._stored_energy(state.ctypes.data, ctypes.byref(self.params)))

    def closed_loop(self, design, transition=None) -> ClosedLoop:
        """A closed loop with ``design`` (see ehspcs_sym.simulate.controllers), on the exact
        transition ``(Phi, Gamma)`` if given, else on the generated Radau IIA step."""
        if self._loop_binding is None:  # once per library: a sweep makes one loop per point
            self._loop_binding = (
                *_loop_types(self.nx, self.nu), self._call("workspace_size", [], ctypes.c_size_t)(),
                self._call("step_init", [ctypes.c_void_p, ctypes.c_double], None),
                self._call("closed_loop_energy", [ctypes.c_void_p] * 5 + [ctypes.c_long] + [ctypes.c_void_p] * 6, ctypes.c_long),
            )
        return ClosedLoop(self, design, transition)

    def step(self, x, u, h: float) -> np.ndarray:
        """One Radau IIA step of size ``h`` from ``x`` under the held input ``u``."""
        state, status = self._stepped(self._step, x, u, h)
        if status != 0:
            raise CodegenError(f"step failed with status {status} ({STEP_STATUS.get(status, 'unknown status')})")
        return state

    def sample(self, x, u, h: float) -> tuple[np.ndarray, int]:
        """``(x(t + h), steps)``: one sample of ``h``, in one Radau IIA step or, where Newton fails,
        in halves down to ``h/1024`` (``<prefix>_step_sample``); ``steps`` is 1 without a failure."""
        state, steps = self._stepped(self._step_sample, x, u, h)
        if steps <= 0:
            raise CodegenError(f"step failed with status {steps} ({STEP_STATUS.get(steps, 'unknown status')}) "
                               f"also in {h / 1024:g} s steps")
        return state, int(steps)

    def sample_estimated(self, x, u, h: float) -> tuple[np.ndarray, int, np.ndarray | None]:
        """:meth:`sample`, and the embedded error estimate of its one step (``<prefix>_step_error``, NX): None
        where the sample took more than one step (a Newton failure halved it) or the step has no estimate (the
        dense Newton layout)."""
        before = np.array(_array(x, self.nx), dtype=np.float64)
        state, steps = self.sample(before, u, h)
        if steps != 1:
            return state, steps, None
        error = np.zeros(max(self.nx, 1))
        held = _array(u, self.nu)
        status = self._step_error(self._workspace[0], ctypes.byref(self.params), before.ctypes.data, held.ctypes.data,
                                  error.ctypes.data)
        return state, steps, (error[: self.nx] if status == 0 else None)

    def advance(self, x, u, h: float) -> tuple[np.ndarray, int]:
        """``(x(t + h), m)``: one sample of ``h`` in ``m`` equal Radau IIA steps, error-controlled as the closed
        loop's samples are (``<prefix>_advance``: ``m`` doubled until two counts agree within 1e-9 of the states,
        or the embedded estimate of each of 1 or 2 steps is within it; at most 4096)."""
        state, steps = self._stepped(self._advance, x, u, h)
        if steps <= 0:
            raise CodegenError(f"step failed with status {steps} ({STEP_STATUS.get(steps, 'unknown status')}) "
                               f"also in {h / 4096:g} s steps")
        return state, int(steps)

    def advance_energy(self, x, u, h: float, energy: np.ndarray) -> tuple[np.ndarray, int]:
        """:meth:`advance`, and ``energy`` (a writeable contiguous float64 vector of :attr:`npowers`) receives the
        integral over the sample of every power of the energy balance
        (:func:`~ehspcs_sym.power_balance.balance_powers` order) by the Radau quadrature of the ``m`` steps kept,
        on their own stages (``<prefix>_advance_energy``, as the closed loop integrates them)."""
        if not _writeable_doubles(energy, (self.npowers,)):
            raise CodegenError(f"expected the energy as a writeable contiguous float64 vector of length {self.npowers}")
        state, steps = self._stepped(lambda w, p, xs, us: self._advance_energy(w, p, xs, us, energy.ctypes.data), x, u, h)
        if steps <= 0:
            raise CodegenError(f"step failed with status {steps} ({STEP_STATUS.get(steps, 'unknown status')}) "
                               f"also in {h / 4096:g} s steps")
        return state, int(steps)

    def advance_halved(self, x, u, h: float, energy: np.ndarray) -> tuple[np.ndarray, int]:
        """:meth:`advance_energy`, and where that sample fails, the sample again in halves, each so again, up to
        :data:`~ehspcs_sym.codegen.c_library.ADVANCE_HALVINGS` times (``<prefix>_advance_halved``, the FMU's
        sub-step): where a step law's flow reverses just before the end of a step of ``h/4096``, that step has
        no Newton solution, and the halves' steps end elsewhere.  Recorded as one sample."""
        if not _writeable_doubles(energy, (self.npowers,)):
            raise CodegenError(f"expected the energy as a writeable contiguous float64 vector of length {self.npowers}")
        state, steps = self._stepped(lambda w, p, xs, us: self._advance_halved(w, p, xs, us, energy.ctypes.data), x, u, h)
        if steps <= 0:
            raise CodegenError(f"step failed with status {steps} ({STEP_STATUS.get(steps, 'unknown status')}) "
                               f"also in {h / 4096:g} s steps, the sample halved")
        return state, int(steps)

    def step_law_sticks(self, x, u, h: float) -> int:
        """``<prefix>_step_law_sticks``: 1 + the index (among
        :func:`~ehspcs_sym.simulate.stuck_steps.step_resistors`) of the first step law of a resistor's own flow
        that sticks at ``x`` under ``u`` (Filippov's sliding condition) within a sample of ``h`` (its flow at
        most ``2 h`` times its rate from 0, moving to 0), or 0 where none does."""
        state = np.array(_array(x, self.nx), dtype=np.float64)
        held = _array(u, self.nu)
        return int(self._step_law_sticks(ctypes.byref(self.params), state.ctypes.data, held.ctypes.data, float(h)))

    def step_law_stick(self, x, u, h: float, energy: np.ndarray | None = None) -> tuple[int, np.ndarray, float]:
        """``<prefix>_step_law_stick`` on the sample of ``h`` from ``x`` under ``u`` that failed: ``(verdict, state,
        at)``, ``at`` the time into the sample at which the sticking law's flow reaches 0.  ``verdict`` 1 + the law's
        index (among :func:`~ehspcs_sym.simulate.stuck_steps.step_resistors`) where nothing loads that flow there:
        ``state`` is the sample's end, held at rest from ``at`` (``energy``, given, receives the sample's integrals);
        0 where the load is within the law's bound (``state`` at the stick); -1 where no stick was located."""
        if energy is not None and not _writeable_doubles(energy, (self.npowers,)):
            raise CodegenError(f"expected the energy as a writeable contiguous float64 vector of length {self.npowers}")
        at = ctypes.c_double()
        pointer = None if energy is None else energy.ctypes.data
        state, verdict = self._stepped(lambda w, p, xs, us: self._step_law_stick(w, p, xs, us, pointer, ctypes.byref(at)),
                                       x, u, h)
        return int(verdict), state, float(at.value)

    def advance_record(self) -> AdvanceRecord:
        """What :meth:`advance` and :meth:`advance_energy` recorded since :meth:`reset_advance_record` (or the
        workspace's making, for a new ``h``): the samples that ended at ``h/4096`` without meeting the tolerance."""
        return _advance_record(self, None if self._workspace is None else self._workspace[0])

    def reset_advance_record(self) -> None:
        """Forget what the samples so far recorded (:meth:`advance_record`)."""
        if self._workspace is not None:
            self._call("advance_reset", [ctypes.c_void_p], None)(self._workspace[0])

    def _stepped(self, function, x, u, h: float):
        if self._workspace is None or self._workspace[1] != h:
            size = self._call("workspace_size", [], ctypes.c_size_t)()
            buffer = (ctypes.c_char * size)()
            self._call("step_init", [ctypes.c_void_p, ctypes.c_double], None)(buffer, h)
            self._workspace = (buffer, h)
        state = np.array(_array(x, self.nx), dtype=np.float64)
        held = _array(u, self.nu)
        return state, function(self._workspace[0], ctypes.byref(self.params), state.ctypes.data, held.ctypes.data)


_LOOP_DOUBLES = ("lam", "a0", "a1", "a2", "b", "b_load", "phi", "k0", "gain_small", "gain_medium", "gain_big", "rate_scale", "kp", "ki")
_LOOP_LIMITS = ("i_max", "current_alpha", "current_gain", "current_emf", "omega_max", "speed_band")


@dataclasses.dataclass(frozen=True)
class AdvanceRecord:
    """``<prefix>_advance_unmet``: of ``advanced`` samples, ``unmet`` ended at ``h/4096`` without meeting the
    tolerance (a switch of a step inside them, resolved to about ``h/4096``); ``first`` the index among them of
    the first such (-1: none); ``bound`` (NX) each state's error bound summed over those samples, ``worst`` (NX)
    its largest in one of them (the sum of each step's embedded estimate, or the difference of the counts 2048
    and 4096, the larger where both exist); ``kept[k]`` how many of the samples kept the count ``2^k``
    (``<prefix>_advance_counts``, ``k = 0 ... 12``)."""

    advanced: int
    unmet: int
    first: int
    bound: np.ndarray
    worst: np.ndarray
    kept: tuple[int, ...] = (0,) * 13


def _advance_record(model: CompiledModel, workspace) -> AdvanceRecord:
    """Read ``<prefix>_advance_unmet`` of ``workspace`` (None: nothing advanced yet)."""
    bound, worst = np.zeros(max(model.nx, 1)), np.zeros(max(model.nx, 1))
    if workspace is None:
        return AdvanceRecord(0, 0, -1, bound[: model.nx], worst[: model.nx])
    advanced, first = ctypes.c_long(), ctypes.c_long()
    read = model._call("advance_unmet", [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p, _DOUBLES, _DOUBLES],
                       ctypes.c_long)
    unmet = read(workspace, ctypes.byref(advanced), ctypes.byref(first), bound.ctypes.data, worst.ctypes.data)
    kept = (ctypes.c_long * 13)()
    model._call("advance_counts", [ctypes.c_void_p, ctypes.c_void_p], ctypes.c_long)(workspace, kept)
    return AdvanceRecord(int(advanced.value), int(unmet), int(first.value), bound[: model.nx], worst[: model.nx],
                         tuple(int(k) for k in kept))


def _set_min_substeps(model: CompiledModel, workspace, m: int) -> int:
    """``<prefix>_advance_min_substeps``: every later sample of ``workspace`` starts at no fewer than ``m`` equal
    steps (rounded up to a power of two, at most 4096 by the C); returns the count set."""
    return int(model._call("advance_min_substeps", [ctypes.c_void_p, ctypes.c_long], ctypes.c_long)(workspace, int(m)))


def _loop_types(nx: int, nu: int):
    """ctypes mirrors of ``P_loop`` and ``P_loop_state`` (field order as in the header)."""
    loop = type("Loop", (ctypes.Structure,), {"_fields_": [
        ("kind", ctypes.c_int), ("h", ctypes.c_double), ("u_max", ctypes.c_double),
        ("input_u", ctypes.c_int), ("input_load", ctypes.c_int), ("output_x", ctypes.c_int), ("output_v", ctypes.c_int),
        ("output_i", ctypes.c_int), ("output_omega", ctypes.c_int),
        *[(name, ctypes.c_double) for name in _LOOP_DOUBLES],
        ("u_rest", ctypes.c_double), ("x_rest", ctypes.c_double),
        ("observer_phi", ctypes.c_double * 9), ("observer_gamma", ctypes.c_double * 12),
        *[(name, ctypes.c_double) for name in _LOOP_LIMITS],
        ("phi_matrix", ctypes.c_void_p), ("gamma_matrix", ctypes.c_void_p), ("offset_vector", ctypes.c_void_p),
    ]})
    state = type("LoopState", (ctypes.Structure,), {"_fields_": [
        ("u", ctypes.c_double * max(nu, 1)), ("integral", ctypes.c_double), ("s", ctypes.c_double),
        ("s_prev", ctypes.c_double), ("started", ctypes.c_int),
        ("z", ctypes.c_double * 3), ("u_prev", ctypes.c_double), ("load_prev", ctypes.c_double),
    ]})
    return loop, state


class ClosedLoop:
    """One closed-loop run in the generated C, advanced in chunks (state carried between them)."""

    def __init__(self, model: "CompiledModel", design, transition: tuple[np.ndarray, ...] | None):
        """``transition``: ``(Phi, Gamma)`` of the exact hold, or ``(Phi, Gamma, c_h)`` of an affine plant's
        ``x+ = Phi x + Gamma u + c_h``; None for the Radau step."""
        self.model = model
        Loop, State, size, step_init, self._run = model._loop_binding
        self.config, self.state = Loop(), State()
        self.config.kind = 0 if design.kind == "smc" else 1
        for name in ("h", "u_max", "input_u", "input_load", "output_x", "output_v", "output_i", "output_omega",
                     *_LOOP_DOUBLES, "u_rest", "x_rest", *_LOOP_LIMITS):
            setattr(self.config, name, getattr(design, name))
        self.config.observer_phi[:], self.config.observer_gamma[:] = design.observer_phi, design.observer_gamma
        self._transition = None
        if transition is not None:
            self._transition = tuple(np.asfortranarray(m, dtype=np.float64) for m in transition)  # column-major, kept alive
            shapes = tuple(m.shape for m in self._transition)
            expected = ((model.nx, model.nx), (model.nx, model.nu), (model.nx,))
            if shapes not in (expected[:2], expected):
                raise CodegenError(f"expected a transition (Phi, Gamma) or (Phi, Gamma, c_h) of shapes "
                                   f"{', '.join(map(str, expected))}, got {shapes}")
            self.config.phi_matrix, self.config.gamma_matrix = (m.ctypes.data for m in self._transition[:2])
            if len(self._transition) == 3:
                self.config.offset_vector = self._transition[2].ctypes.data
        self.workspace = (ctypes.c_char * size)()
        step_init(self.workspace, design.h)

    def run(self, x: np.ndarray, x_ref: np.ndarray, load: np.ndarray, logs: tuple[np.ndarray, ...] | None = None,
            energies: np.ndarray | None = None):
        """Advance ``len(x_ref)`` samples from ``x`` (in place); returns (states, inputs, outputs, failed sample or None).

        ``logs``: the three arrays the C writes the samples' states, inputs and outputs into, as
        :meth:`new_logs` makes them (rows ``k:k+n`` of logs made once for a whole run, so a run in
        chunks is not stacked, nor its memory touched twice); default new ones.  The C writes every
        entry of the rows it runs; the rows after a failed sample, and the spare column of a size of
        0, are set to zero here.  ``energies`` (on the Radau step only; ``(n, NPOWERS)``, as
        :meth:`new_energy_log` makes it): row ``k`` receives the integral over sample ``k`` of every
        power of the energy balance (:func:`~ehspcs_sym.power_balance.balance_powers` order), by the
        quadrature of the steps the loop kept on their own stages (``<prefix>_advance_energy``).

        Raises
        ------
        CodegenError
            For an ``x`` or logs of another shape, type or layout than the C writes (``x``: a writeable
            contiguous float64 vector of the model's states; the logs: as :meth:`new_logs` gives).
        """
        n = len(x_ref)
        m = self.model
        if not _writeable_doubles(x, (m.nx,)):
            raise CodegenError(f"expected the state as a writeable contiguous float64 vector of length {m.nx}")
        logs = self.new_logs(n) if logs is None else tuple(logs)
        shapes = [(n, max(size, 1)) for size in (m.nx, m.nu, m.ny)]
        if len(logs) != 3 or not all(_writeable_doubles(log, shape) for log, shape in zip(logs, shapes)):
            raise CodegenError(f"expected three writeable C-contiguous float64 logs of shapes {shapes}")
        if energies is not None and (self._transition is not None or not _writeable_doubles(energies, (n, m.npowers))):
            raise CodegenError(f"an energy log is written on the Radau step only, as a writeable C-contiguous float64 array of shape {(n, m.npowers)}")
        refs = [np.ascontiguousarray(v, dtype=np.float64) for v in (x_ref, load)]
        done = self._run(
            ctypes.byref(self.config), ctypes.byref(self.state), ctypes.byref(m.params), self.workspace,
            x.ctypes.data, n, refs[0].ctypes.data, refs[1].ctypes.data, *(log.ctypes.data for log in logs),
            None if energies is None else energies.ctypes.data,
        )
        failed = None if done == n else -done - 1
        for log, size in zip(logs, (m.nx, m.nu, m.ny)):
            if failed is not None:
                log[failed + 1:] = 0.0
            if size == 0:
                log[:, 0] = 0.0  # the spare column of a size of 0, which the C never writes
        return logs[0][:, : m.nx], logs[1][:, : m.nu], logs[2][:, : m.ny], failed

    def advance_record(self) -> AdvanceRecord:
        """What the Radau step's samples of this loop recorded (:meth:`CompiledModel.advance_record`): sample
        ``k`` of the run is the ``k``-th advanced, over all chunks."""
        return _advance_record(self.model, self.workspace)

    def min_substeps(self, m: int) -> int:
        """Start every later Radau sample of this loop at no fewer than ``m`` equal steps (``<prefix>_advance_min_substeps``:
        a power of two up to 4096; 1, the default, lets the error control choose from one step); returns the count set."""
        return _set_min_substeps(self.model, self.workspace, m)

    def new_logs(self, samples: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """State, input and output logs for ``samples`` samples (one spare column for a size of 0), not
        initialised (:meth:`run` writes every entry), consecutive in one block
        (:func:`~ehspcs_sym.codegen.log_block.log_block`: in huge pages from 2 MiB)."""
        m = self.model
        return log_block(tuple(max(size, 1) for size in (m.nx, m.nu, m.ny)), samples)

    def new_energy_log(self, samples: int) -> np.ndarray:
        """A zeroed energy log for ``samples`` samples (see :meth:`run`)."""
        return np.zeros((samples, self.model.npowers))


def _writeable_doubles(array, shape: tuple[int, ...]) -> bool:
    """Whether the C may write ``shape`` float64 values, in C order, at ``array.ctypes.data``."""
    return (isinstance(array, np.ndarray) and array.shape == shape and array.dtype == np.float64
            and array.flags.c_contiguous and array.flags.writeable)


def _array(values, size: int) -> np.ndarray:
    """``values`` as a contiguous float64 vector of ``size`` (one spare element if empty)."""
    array = np.ascontiguousarray(values, dtype=np.float64)
    if array.shape != (size,):
        raise CodegenError(f"expected a vector of length {size}, got shape {array.shape}")
    return array if size else np.zeros(1)


def _matrix(values, width: int, rows: int | None = None) -> np.ndarray:
    """``values`` as a C-contiguous float64 ``(rows, width)`` array (one spare column if ``width`` is 0)."""
    array = np.ascontiguousarray(values, dtype=np.float64)
    if array.ndim != 2 or array.shape[1] != width or (rows is not None and array.shape[0] != rows):
        raise CodegenError(f"expected rows of length {width}{'' if rows is None else f' ({rows} of them)'}, got shape {array.shape}")
    return array if width else np.zeros((array.shape[0], 1))


KEY_SYMBOL = "library_key"
"""``<prefix>_library_key``: the string constant of a cached library that names its key (``ehspcs-library-key/1:<key>``)."""


def library_sources(system: SymbolicSystem, prefix: str, key: str) -> dict[str, str]:
    """The C of the cached library: every parameter default zero, so no value is ever baked in, and the unit
    ``<prefix>_library_key.c`` defining ``const char <prefix>_library_key[]``, the text of
    :func:`~ehspcs_sym.codegen.cache.library_identity` of ``key`` (the cache and :class:`CompiledModel` check it)."""
    zeros = {name: 0.0 for name in system.parameters}
    line = f"Compiled-library cache of ehspcs_sym {ehspcs_sym.__version__}; structure key {key}; parameter values are pushed at run time."
    sources = render_library(system, CLibraryOptions(prefix, line, zeros))
    name = f"{prefix}_{KEY_SYMBOL}"
    sources[f"{name}.c"] = (f"/* The key this library was built for: the compiled-library cache loads it for that key only. */\n"
                            f"extern const char {name}[];\nconst char {name}[] = \"{library_identity(key)}\";\n")
    return sources


def library_stem(prefix: str, key: str) -> str:
    """The cache entry's name: ``lib<prefix>-<key>`` (``.so`` and ``.sha256``)."""
    return f"lib{prefix}-{key[:32]}"


def build_library(system: SymbolicSystem, prefix: str | None = None, structure: str | None = None) -> CompiledModel:
    """Generate, compile (once per structure, see :func:`library_key`) and load a model's C library,
    with the parameter values of ``system`` pushed into its struct (``structure``: as :func:`library_key`)."""
    prefix = prefix or system.graph.name
    key = library_key(system, prefix, structure)
    stem = library_stem(prefix, key)

    def build(scratch: Path) -> Path:
        return compile_shared(library_sources(system, prefix, key), scratch / f"lib{prefix}.so")

    target, digest = cached_entry(stem, key, build)
    try:
        return CompiledModel(system, target, prefix, key)
    except LibraryKeyMismatch as refused:  # it passed the cache's checks of its bytes: a damaged or planted entry
        evict(stem, digest)
        logger.warning("%s; its cache entry was removed and built again", refused.summary())
    target, _ = cached_entry(stem, key, build)
    try:
        return CompiledModel(system, target, prefix, key)
    except LibraryKeyMismatch as refused:  # the first library stayed loaded in this process, or a new one is bad
        raise CodegenError(f"{refused.summary()} (it was built again and is still refused); delete {target} and "
                           f"{target.with_suffix('.sha256')}, and run again") from None
