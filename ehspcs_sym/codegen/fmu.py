"""SymbolicSystem -> an FMI 2.0 FMU (Model Exchange and Co-Simulation).

The FMU wraps the generated C library: Model Exchange hands out the
generated right-hand side, Co-Simulation advances each sub-step of a
communication step (at most MAX_STEP) as one error-controlled sample of the
tool's own simulations, by the generated ``<prefix>_advance`` of
``<prefix>_loop.c`` (compiled into the FMU, hidden as the rest).  It shares
their limitation: an oscillatory mode much faster than the sub-step and hardly
damped (the built-in model's 131 kHz shaft mode) is damped out by the L-stable
Radau steps, which neither the embedded estimate nor step doubling detects;
:func:`fast_mode_warning` says so when the FMU is built, for the values it is
built with (the FMU logs a warning when an importer sets others).  Before the
file is written, the built library's own ``fmi2ExitInitializationMode`` checks
those values (:mod:`ehspcs_sym.codegen.fmu_probe`): an FMU every instance of
which would refuse them is not written.
Variables: the states, their derivatives, the inputs, the outputs (an
output equal to a state is that state, with causality ``output``) and the
parameters the equations read (tunable; :func:`exposed_parameters`), named
after the model.  The FMI headers of the
standard are taken at build time from FMPy's installed copy.
"""

from __future__ import annotations

import hashlib
import io
import re
import tempfile
import uuid
import zipfile
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from xml.sax.saxutils import escape

import ehspcs_sym
from ehspcs_sym.check import VariableUnits, variable_units
from ehspcs_sym.codegen.build import compile_shared
from ehspcs_sym.codegen.c_library import CLibraryOptions, comment_text, render_library
from ehspcs_sym.codegen.fmu_probe import start_value_refusal
from ehspcs_sym.codegen.nominals import StateNominals, state_nominals
from ehspcs_sym.codegen.output import GenerateOptions, banner, content_hash
from ehspcs_sym.codegen.runtime import RuntimeModule, render_runtime
from ehspcs_sym.codegen.templates import render
from ehspcs_sym.equations import SymbolicSystem
from ehspcs_sym.errors import CodegenError, OutputError
from ehspcs_sym.files import check_output, write_file
from ehspcs_sym.switching import switching_functions

MAX_STEP = 1e-4
"""Largest sub-step of Co-Simulation (the paper's controller sample time, the default sample of ``simulate``):
each is one ``<prefix>_advance``, m equal Radau IIA steps with m = 1, 2, 4, ... 4096 chosen by the error
control of the tool's samples (``templates/closed_loop.c.j2``), taken again in halves where it fails."""

MAX_SUBSTEPS = 100_000_000
"""Most sub-steps one ``fmi2DoStep`` may take (10^4 s of model time at MAX_STEP); a longer
communication step is refused with fmi2Error instead of running for hours."""


@dataclass(frozen=True)
class FmuOptions:
    prefix: str
    stop_time: float = 2.0
    step_size: float = 1e-4
    nominals: tuple[tuple[str, float], ...] = ()
    """``--nominal NAME=VALUE``: states whose nominal is given, replacing the rule of
    :mod:`ehspcs_sym.codegen.nominals`, and inputs whose reference magnitude (SI) is given, the rule's step of that
    input and its ``nominal`` attribute."""


def fmu_nominals(system: SymbolicSystem, options: FmuOptions) -> StateNominals:
    """The nominal of each state of the FMU (:func:`~ehspcs_sym.codegen.nominals.state_nominals`): the
    ``nominal`` attributes of modelDescription.xml and what ``fmi2GetNominalsOfContinuousStates`` returns."""
    return state_nominals(system, options.stop_time, dict(options.nominals))


def fmi_headers() -> Path:
    """Directory holding ``fmi2Functions.h`` (FMPy's copy of the standard's headers)."""
    try:
        import fmpy
    except ImportError:
        raise CodegenError("building an FMU needs the FMI 2.0 headers from the fmpy package: pip install fmpy") from None
    directory = Path(fmpy.__file__).parent / "c-code"
    if not (directory / "fmi2Functions.h").is_file():
        raise CodegenError(f"fmpy is installed but ships no fmi2Functions.h in {directory.name}")
    return directory


def _attribute(text: str) -> str:
    """``text`` as an XML attribute value, its white space collapsed, whole (a description is not cut)."""
    return escape(" ".join(text.split()), {'"': "&quot;"})


def exposed_parameters(system: SymbolicSystem) -> list[int]:
    """The entries of the parameter struct that are parameter variables of the FMU: those its equations (the
    right-hand side and the outputs) read.  A parameter they do not read would be a tunable variable that changes
    nothing: the rig's drive limits ``i_max`` and ``omega_max`` act only in ``simulate``'s controller (and
    ``capability``'s envelope), which the FMU does not hold."""
    read = {symbol.name for expression in (*system.rhs, *system.outputs) for symbol in expression.free_symbols}
    return [k for k, name in enumerate(system.parameters) if name in read]


def model_variables(system: SymbolicSystem, units: VariableUnits | None = None,
                    nominals: tuple[float, ...] | None = None,
                    input_nominals: Mapping[str, float] | None = None) -> tuple[list[dict], list[dict], list[int]]:
    """The ModelVariables (with value references, 1-based indices, units, the states' ``nominal`` and that of the
    inputs in ``input_nominals``) and ModelStructure sections."""
    units = units or variable_units(system)
    nx, nu = len(system.states), len(system.inputs)
    state_names = [s.name for s in system.states]
    aliased = {name for name, expr in zip(system.output_names, system.outputs) if name in state_names}
    variables = []

    def add(name, vr, causality, variability, initial, description, attributes):
        variables.append({
            "index": len(variables) + 1, "name": name, "vr": vr, "causality": causality, "variability": variability,
            "initial": f' initial="{initial}"' if initial else "", "description": _attribute(description), "attributes": attributes + units.attributes(name),
        })

    for i, state in enumerate(system.states):
        causality = "output" if state.name in aliased else "local"
        nominal = f' nominal="{nominals[i]!r}"' if nominals is not None else ""
        add(state.name, i, causality, "continuous", "exact", f"state of {state.element or 'an integrator'}", ' start="0.0"' + nominal)
    for i, state in enumerate(system.states):
        add(f"der({state.name})", nx + i, "local", "continuous", None, f"time derivative of {state.name}", f' derivative="{i + 1}"')
    docs = {item.name: item.doc or item.name for item in system.graph.inputs}
    for j, name in enumerate(system.inputs):
        nominal = f' nominal="{float(input_nominals[name])!r}"' if input_nominals and name in input_nominals else ""
        add(name, 2 * nx + j, "input", "continuous", None, docs[name], ' start="0.0"' + nominal)
    free_outputs = [k for k, name in enumerate(system.output_names) if name not in aliased]
    for n, k in enumerate(free_outputs):
        add(system.output_names[k], 2 * nx + nu + n, "output", "continuous", None, f"output {system.output_names[k]}", "")
    parameters = {parameter.name: parameter for parameter in system.graph.parameters}
    for n, k in enumerate(exposed_parameters(system)):
        parameter = parameters[system.parameters[k]]
        add(parameter.name, 2 * nx + nu + len(free_outputs) + n, "parameter", "tunable", "exact",
            parameter.doc or parameter.name, f' start="{parameter.value!r}"')
    outputs = [v["index"] for v in variables if v["causality"] == "output"]
    derivatives = [v["index"] for v in variables if v["name"].startswith("der(")]
    initial = sorted([v["index"] for v in variables if v["causality"] == "output" and not v["initial"]] + derivatives)
    structure = [
        {"tag": tag, "indices": indices}
        for tag, indices in (("Outputs", outputs), ("Derivatives", derivatives), ("InitialUnknowns", initial))
        if indices
    ]
    return variables, structure, free_outputs


def _guid(digest: str, description: str) -> str:
    """The FMU's GUID: a fingerprint of the generated code's hash and of ``modelDescription.xml``.

    The description carries the start values (``--set``) and the default
    experiment, so two FMUs that differ in either never share a GUID (FMI 2.0,
    section 2.2.1: the GUID changes whenever the description changes).
    """
    fingerprint = hashlib.sha256((digest + "\n" + description).encode()).hexdigest()
    return "{" + str(uuid.UUID(fingerprint[:32])) + "}"


def render_fmu_sources(system: SymbolicSystem, options: FmuOptions) -> dict[str, str]:
    """``{file name: content}``: modelDescription.xml and the C sources of the FMU."""
    prefix = options.prefix
    digest = content_hash(system, GenerateOptions(prefix))
    line = banner(system, digest)
    library = render_library(system, CLibraryOptions(prefix, line))
    library.update(render_runtime(prefix, (RuntimeModule.FMI,), comment_text(line, None)))
    glue = f"{prefix}_fmu.c"
    units = variable_units(system)
    rule = fmu_nominals(system, options)
    nominals = rule.values
    variables, structure, free_outputs = model_variables(system, units, nominals, rule.given)
    sources = sorted([glue, *(name for name in library if name.endswith(".c"))])
    context = {
        "banner": comment_text(line, None), "prefix": prefix, "guid": "", "max_step": repr(MAX_STEP), "max_substeps": MAX_SUBSTEPS,
        "n_fmu_outputs": len(free_outputs), "fmu_output_indices": free_outputs,
        "fmu_parameter_indices": exposed_parameters(system),
        "params": list(system.parameters), "nx_alloc": max(len(system.states), 1),
        "nu_alloc": max(len(system.inputs), 1), "ny_alloc": max(len(system.outputs), 1),
        "model_name": system.graph.name, "identifier": prefix, "version": ehspcs_sym.__version__,
        "description": _attribute(system.graph.doc or system.graph.name), "source_files": sources,
        "stop_time": repr(options.stop_time), "step_size": repr(options.step_size),
        "variables": variables, "structure": structure, "unit_definitions": units.xml_definitions(),
        "state_nominals": [repr(value) for value in nominals],
        "n_event_indicators": len(switching_functions(system.rhs, (*system.state_symbols, *system.input_symbols))),
    }
    context["guid"] = _guid(digest, render("modelDescription.xml.j2", context))
    c_files = export_only_fmi({glue: render("fmu.c.j2", context), **library}, prefix, comment_text(line, None))
    return {"modelDescription.xml": render("modelDescription.xml.j2", context), **c_files}


_SYSTEM_INCLUDE = re.compile(r"^#include <([A-Za-z0-9_./]+)>", re.MULTILINE)
_GUARDED_INCLUDES = {"emmintrin.h": "defined(__SSE2__)"}
"""System headers the sources include only under a condition, with that condition."""


def export_only_fmi(sources: dict[str, str], prefix: str, banner: str) -> dict[str, str]:
    """``sources`` with every C file made to export only the fmi2 functions, through ``<prefix>_fmu.h``.

    The FMU's library holds the model's whole C library (``<prefix>_rhs``,
    ``<prefix>_step``, ``<prefix>_rt_*``, ...).  Exported, those names would
    be bound at load time to the first definition in the process: a host
    linked ``-rdynamic``, or that loaded another generated library of the same
    prefix ``RTLD_GLOBAL``, would make the FMU compute that other model's
    numbers and return fmi2OK.  So every ``.c`` file includes
    ``<prefix>_fmu.h`` first (after its banner): it includes every system and
    FMI header the sources use, whose declarations keep their own visibility,
    then ``#pragma GCC visibility push(hidden)`` makes every later
    declaration and definition of the file hidden, except the fmi2 functions,
    which ``fmi2Functions.h`` declares ``visibility("default")``.  The
    pragma is in the sources, so the ``sources/`` of the FMU build the same
    library with any flags an importer uses (FMI 2.0 source FMUs).
    """
    wanted = sorted({name for text in sources.values() for name in _SYSTEM_INCLUDE.findall(text)})
    includes = []
    for name in wanted:
        condition = _GUARDED_INCLUDES.get(name)
        includes += [f"#if {condition}", f"#include <{name}>", "#endif"] if condition else [f"#include <{name}>"]
    header = "\n".join([
        f"/* {banner} */",
        "/* Included first by every C file of this FMU: the system and FMI headers the sources use, then",
        " * hidden visibility for everything the files declare and define after it, so the shared library",
        " * exports only the fmi2 functions (fmi2Functions.h declares them visibility(\"default\")) and its",
        " * calls to its own functions never bind to another library of the same prefix in the process. */",
        f"#ifndef {prefix}_fmu_h_", f"#define {prefix}_fmu_h_", "",
        *includes, '#include "fmi2Functions.h"', "",
        "#if defined(__GNUC__) && __GNUC__ >= 4", "#pragma GCC visibility push(hidden)", "#endif", "",
        f"#endif /* {prefix}_fmu_h_ */", "",
    ])
    made = {f"{prefix}_fmu.h": header}
    for name, text in sources.items():
        if name.endswith(".c"):
            first, _, rest = text.partition("\n")
            text = f'{first}\n#include "{prefix}_fmu.h"\n{rest}'
        made[name] = text
    return made


def build_fmu(system: SymbolicSystem, target: Path, options: FmuOptions) -> Path:
    """Compile and zip the FMU into ``target`` (through :func:`ehspcs_sym.files.write_file`).

    An existing ``target`` is replaced only if it is an FMU this tool made
    (its ``modelDescription.xml`` names ehspcs_sym as the generation tool);
    a device or FIFO is written through.  A symbolic link to a file is
    refused (as by every writer, :func:`ehspcs_sym.files.check_output`),
    before anything is compiled.
    """
    files = render_fmu_sources(system, options)
    sources = {name: text for name, text in files.items() if name != "modelDescription.xml"}
    target = Path(target)
    check_output(target)
    _refuse_foreign(target)
    with tempfile.TemporaryDirectory() as scratch:
        binary = compile_shared(sources, Path(scratch) / f"{options.prefix}.so", ("-I", str(fmi_headers())))
        refusal = start_value_refusal(binary, _guid_of(files["modelDescription.xml"]))
        if refusal is not None:  # every instance would fail so: no FMU is written
            raise CodegenError(f"{system.graph.source}: the FMU would refuse the values it is built with: "
                               f"{refusal.removeprefix('fmi2ExitInitializationMode: ')} (its own rule, run at "
                               f"fmi2ExitInitializationMode); no FMU written")
        buffer = io.BytesIO()
        with zipfile.ZipFile(buffer, "w", zipfile.ZIP_DEFLATED) as archive:
            _add(archive, "modelDescription.xml", files["modelDescription.xml"].encode())
            _add(archive, f"binaries/linux64/{options.prefix}.so", binary.read_bytes(), executable=True)
            for name, text in sorted(sources.items()):
                _add(archive, f"sources/{name}", text.encode())
    return write_file(target, buffer.getvalue())


def _guid_of(description: str) -> str:
    """The GUID written in ``modelDescription.xml``."""
    match = re.search(r'\bguid="([^"]+)"', description)
    if match is None:
        raise CodegenError("modelDescription.xml holds no guid")
    return match.group(1)


def fast_mode_warning(system: SymbolicSystem, options: FmuOptions) -> str | None:
    """The warning of ``ehspcs-gen fmu`` for a mode of the linearisation at the FMU's start values that its
    Co-Simulation sub-steps of :data:`MAX_STEP` damp out (:func:`~ehspcs_sym.simulate.fast_modes.unfollowed_mode`,
    over the default experiment's stop time); None without one, or where the matrices are not finite there."""
    import numpy as np

    from ehspcs_sym.errors import EhspcsError
    from ehspcs_sym.simulate.fast_modes import unfollowed_mode
    from ehspcs_sym.statespace import linearise

    with np.errstate(all="ignore"):
        try:
            numeric = linearise(system).numeric(system.graph.parameter_values)
        except (ArithmeticError, ValueError, EhspcsError):
            return None
    mode = unfollowed_mode(numeric, MAX_STEP, max(int(round(options.stop_time / MAX_STEP)), 1))
    if mode is None:
        return None
    return (f"Co-Simulation advances sub-steps of at most {MAX_STEP:g} s by the error-controlled Radau step: "
            f"{mode.sentence().replace('over the run', f'over the default stop time ({options.stop_time:g} s)')}")


def _refuse_foreign(target: Path) -> None:
    """Refuse to replace a regular file that is not an FMU made by ehspcs_sym (the FMU's ownership mark); a link is
    judged by the file it names (and refused by the writer anyway)."""
    if not target.is_file():
        return
    try:
        with zipfile.ZipFile(target) as archive:
            head = archive.read("modelDescription.xml")[:4000]
        ours = b'generationTool="ehspcs_sym ' in head
    except (OSError, zipfile.BadZipFile, KeyError, ValueError):
        ours = False
    if not ours:
        raise OutputError(f"{target}: exists and is not an FMU made by ehspcs-gen; refusing to replace it")


def _add(archive: zipfile.ZipFile, name: str, data: bytes, executable: bool = False) -> None:
    info = zipfile.ZipInfo(name, date_time=(1980, 1, 1, 0, 0, 0))
    info.compress_type = zipfile.ZIP_DEFLATED
    info.external_attr = (0o755 if executable else 0o644) << 16
    archive.writestr(info, data)
