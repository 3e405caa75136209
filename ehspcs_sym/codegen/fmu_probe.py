"""The FMU's own check of the values it is built with, run on its binary before the FMU is written.

``ehspcs-gen fmu`` bakes the model's values (``--set`` included) into the FMU
as its start values.  Some values the reader takes are refused by the
generated ``<prefix>_params_rule`` the FMU runs at
``fmi2ExitInitializationMode`` (``M = 1e-300``: the coefficient ``1/M``
overflows), and such an FMU would fail in every instance.  So the built
shared library is loaded and one Co-Simulation instance is taken through
``fmi2Instantiate``, ``fmi2SetupExperiment``, ``fmi2EnterInitializationMode``
and ``fmi2ExitInitializationMode`` with no value set: the very rule an
importer meets, not a copy of it.  A refusal is the FMU's own log line.

The FMU logs through ``logger(env, name, status, category, "%s", message)``
(``ehspcs_rt_fmi.c``), so the callback here takes the message as the one
argument after the format: on the System V x86-64 ABI of ``binaries/linux64``
a variadic argument is passed as a fixed one would be.
"""

from __future__ import annotations

import ctypes
from pathlib import Path

_LOGGER = ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_char_p,
                           ctypes.c_char_p)
_ALLOCATE = ctypes.CFUNCTYPE(ctypes.c_void_p, ctypes.c_size_t, ctypes.c_size_t)
_FREE = ctypes.CFUNCTYPE(None, ctypes.c_void_p)
_STEP_FINISHED = ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_int)
_CO_SIMULATION = 1


class _Callbacks(ctypes.Structure):
    _fields_ = [("logger", _LOGGER), ("allocateMemory", _ALLOCATE), ("freeMemory", _FREE),
                ("stepFinished", _STEP_FINISHED), ("componentEnvironment", ctypes.c_void_p)]


def _dlclose(library: ctypes.CDLL) -> None:
    """Unload ``library`` (ctypes keeps a library loaded for the life of the process otherwise)."""
    import _ctypes

    _ctypes.dlclose(library._handle)


def start_value_refusal(binary: Path, guid: str) -> str | None:
    """The error line the FMU in ``binary`` (its shared library, GUID ``guid``) logs when an instance with its
    start values leaves initialisation (``fmi2ExitInitializationMode``), or None when it accepts them."""
    libc = ctypes.CDLL(None)
    libc.calloc.restype, libc.calloc.argtypes = ctypes.c_void_p, [ctypes.c_size_t, ctypes.c_size_t]
    libc.free.argtypes = [ctypes.c_void_p]
    errors: list[str] = []

    def log(env, name, status, category, text, message):
        if status >= 3:  # fmi2Error, fmi2Fatal
            errors.append((message or text or b"").decode("utf-8", "replace"))

    callbacks = _Callbacks(_LOGGER(log), _ALLOCATE(libc.calloc), _FREE(libc.free), _STEP_FINISHED(), None)
    library = ctypes.CDLL(str(binary), mode=ctypes.RTLD_LOCAL)
    instantiate = library.fmi2Instantiate
    instantiate.restype = ctypes.c_void_p
    instantiate.argtypes = [ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_char_p,
                            ctypes.POINTER(_Callbacks), ctypes.c_int, ctypes.c_int]
    component = instantiate(b"ehspcs-gen", _CO_SIMULATION, guid.encode(), b"", ctypes.byref(callbacks), 0, 0)
    if not component:
        return errors[0] if errors else "fmi2Instantiate returned no instance"
    for name in ("fmi2EnterInitializationMode", "fmi2ExitInitializationMode", "fmi2FreeInstance"):
        getattr(library, name).argtypes = [ctypes.c_void_p]
    library.fmi2SetupExperiment.argtypes = [ctypes.c_void_p, ctypes.c_int, ctypes.c_double, ctypes.c_double, ctypes.c_int,
                                            ctypes.c_double]
    try:
        status = library.fmi2SetupExperiment(component, 0, 0.0, 0.0, 0, 0.0)
        if status == 0:
            status = library.fmi2EnterInitializationMode(component)
        if status == 0:
            status = library.fmi2ExitInitializationMode(component)
    finally:
        library.fmi2FreeInstance(component)
        _dlclose(library)
    if status == 0:
        return None
    return errors[0] if errors else f"the FMU's initialisation returned status {status}"
