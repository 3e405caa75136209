"""The stiffness a regularised law brings, at an operating point: slopes of the nonlinear resistors and fast eigenvalues.

A smooth law replaces a corner (a valve opening, Coulomb friction, a contact)
by a steep slope: the orifice's ``G0 = Cd A sqrt(2/rho)/sqrt(p_cr)``, the
friction's ``F_C/v_C``, a stop's contact stiffness.  On the storage next to
it, that slope becomes an eigenvalue (``-G0/C`` for a valve on a chamber,
``-slope/m`` for friction on a mass).  :func:`regularisation_notes` lists,
at the operating point, the exact slope of every nonlinear resistor's law
(its derivative with respect to its own port variable) and the eigenvalues of
the linearisation, says which eigenvalue each one introduces (the eigenvalue
of ``A`` nearest its local estimate: minus its slope times the stiffness of
the storages on its junction, ``1/m`` or ``1/C``, within a factor 3), and
warns, naming the element, when one is faster than ``FAST`` 1/s, which a
fixed-step integrator at the controller's sample time cannot follow.
"""

from __future__ import annotations

import numpy as np
import sympy

from ehspcs_sym.derivatives import partial_derivative, stable_diff
from ehspcs_sym.equations import SymbolicSystem
from ehspcs_sym.graph import ElementKind, LawOutput, effort_symbol, flow_symbol, make_symbol

FAST = 1e7
"""Eigenvalues faster than this [1/s] are warned about."""


def regularisation_notes(system: SymbolicSystem, space, numeric) -> tuple[list[str], list[str]]:
    """``(lines, warnings)``: slopes of the nonlinear resistors and the eigenvalues at the operating point."""
    values = {make_symbol(k): sympy.Float(v) for k, v in system.graph.parameter_values.items()}
    point = {make_symbol(k): sympy.Float(v) for k, v in space.operating_point.items()}
    zero = sympy.Float(0)
    state_point = {s.symbol: point.get(s.symbol, zero) for s in system.states}
    state_point.update({make_symbol(n): point.get(make_symbol(n), zero) for n in system.inputs})
    lines, found = [], []
    hessian = None  # the stored energy's Hessian at the point: made at the first resistor that needs it, shared
    for element in system.graph.elements:
        if element.kind is not ElementKind.R or element.law is None or element.law.linear_value is not None:
            continue
        own = flow_symbol(element.name) if element.law.output is LawOutput.EFFORT else effort_symbol(element.name)
        law = element.law.expression
        # a max/min: its branches differentiated one by one (sympy's Heaviside(-p_cr)/(2 sqrt(0)) of a closed deadband
        # orifice is 0/0, its slope 0); a point at the kink itself was refused by the linearisation
        derivative = partial_derivative(law, own) if law.has(sympy.Max, sympy.Min) else stable_diff(law, own)
        if not derivative.free_symbols & ({own} | set(state_point)):
            continue  # a linear law written out (B*f(R)): no regularisation
        (bond,) = system.graph.bonds_of[element.name]
        port = (system.flows if element.law.output is LawOutput.EFFORT else system.efforts)[bond.index]
        at = float(port.xreplace(values).xreplace(state_point))
        what = "damping d effort/d flow" if element.law.output is LawOutput.EFFORT else "conductance d flow/d effort"
        slope = derivative.xreplace(values).xreplace({**state_point, own: sympy.Float(at)})
        if not (slope.is_number and slope.is_finite and not slope.has(sympy.DiracDelta)):  # sign(f)' = 2 DiracDelta(f) at f = 0
            lines.append(f"nonlinear {element.name}: no {what} at {own.name} = {at:.4g} (the law has a kink there)")
            continue
        slope = float(slope)
        if slope != 0 and hessian is None:
            hessian = StorageHessian(system, {**values, **state_point})
        local = 0.0 if slope == 0 else local_eigenvalue(system, element, slope, {**values, **state_point}, hessian)
        lines.append(f"nonlinear {element.name}: {what} = {slope:.4g} at {own.name} = {at:.4g}")
        found.append((element.name, local))
    if not lines:  # no regularised law: nothing to place among the eigenvalues (and no linear analysis to import)
        return [], []
    eigenvalues, unresolved = _operating_eigenvalues(space, numeric, system.graph.parameter_values)
    fastest = float(np.abs(eigenvalues).max()) if eigenvalues.size else 0.0
    warnings = []
    for name, local in found:
        if local is None or local == 0:
            lines.append(f"  {name}: its local estimate cannot be made (its port variable depends on a state without a stored "
                         "energy, or the energy's Hessian is singular there)"
                         if local is None else f"  {name}: no eigenvalue of its own here (its slope is 0)")
            continue
        nearest = _nearest(eigenvalues, local)
        lines.append(f"  {name}: its eigenvalue {_shown(nearest)} 1/s (the one nearest its local estimate, "
                     f"-slope x the stiffness of the storages it acts on, {_shown(local)} 1/s)" if nearest is not None else
                     f"  {name}: local estimate {_shown(local)} 1/s, no eigenvalue of A within a factor 3")
        if nearest is not None and abs(nearest) > FAST:
            warnings.append(f"the regularisation of {name} introduces an eigenvalue of {_shown(nearest, 3)} 1/s at the operating "
                            f"point, faster than {FAST:g} 1/s: too steep for a fixed step; widen its band or width")
    lines.append("eigenvalues at the operating point: " + (", ".join(_shown(v) for v in sorted(eigenvalues, key=abs))
                                                            if unresolved is None else f"not listed: {unresolved}"))
    if fastest > FAST and not warnings:
        quickest = eigenvalues[int(np.argmax(np.abs(eigenvalues)))]
        warnings.append(f"an eigenvalue of {_shown(quickest, 3)} 1/s at the operating point is faster than {FAST:g} 1/s: a "
                        "regularisation is too steep for a fixed step; widen its band or width")
    return lines, warnings


def _operating_eigenvalues(space, numeric, values) -> tuple[np.ndarray, str | None]:
    """The eigenvalues of the balanced A, those in its null space exactly 0 once the count is checked
    (:func:`~ehspcs_sym.analysis.zero_modes.check_zero_modes`): the rig's integrator was printed as
    ``6.502e-30+0j``, a positive rounding of its exact 0.  When the check refuses (a slow mode that
    double precision cannot tell from 0 beside a 1e9 1/s one), the plain eigenvalues still name the
    fast modes, and the reason replaces the list."""
    if not numeric.A.size:
        return np.array([]), None
    from ehspcs_sym.analysis.linear import AnalysisError, BalancedSystem, eigen
    from ehspcs_sym.analysis.zero_modes import check_zero_modes

    try:
        check_zero_modes(space, numeric, values)
    except AnalysisError as refused:
        return np.linalg.eigvals(numeric.A), str(refused)
    return eigen(BalancedSystem.of(numeric))[0], None


def _shown(value: complex, digits: int = 4) -> str:
    """``-3.426`` for a real eigenvalue, ``-0.01131+8.22e+05j`` for a complex one (a zero without its sign)."""
    value = complex(value)
    real = value.real + 0.0  # -0.0 + 0.0 is 0.0: no "-0"
    return f"{real:.{digits}g}" if value.imag == 0 else f"{real:.{digits}g}{value.imag:+.{digits}g}j"


def _nearest(eigenvalues: np.ndarray, local: float):
    """The eigenvalue closest to ``local`` on a logarithmic scale of the magnitude, if within a factor 3."""
    if not eigenvalues.size or local == 0:
        return None
    gaps = np.abs(np.log(np.maximum(np.abs(eigenvalues), 1e-300) / abs(local)))
    k = int(np.argmin(gaps))
    return eigenvalues[k] if gaps[k] < np.log(3.0) else None


class StorageHessian:
    """The Hessian ``Q`` of the stored energy ``H(x)`` at an operating point, made once for every resistor.

    ``H`` is a sum of per-storage energies, each in one state or a few (a merged storage): ``Q`` is block
    diagonal, its blocks the groups of states that share an energy term.  Only those entries are
    differentiated (``sum(len(term states)^2)`` derivatives, not ``n^2`` per resistor: the 50-orifice chain's
    ``inspect`` took over 120 s), the scaled blocks' singular values give the condition number of the
    whole scaled ``Q`` (the union of its blocks'), and each block is solved on its own.
    """

    def __init__(self, system: SymbolicSystem, point: dict):
        symbols = [state.symbol for state in system.states]
        index = {x: k for k, x in enumerate(symbols)}
        terms_of: dict[tuple[int, int], list] = {}
        parent = list(range(len(symbols)))

        def root(k: int) -> int:
            while parent[k] != k:
                parent[k] = parent[parent[k]]
                k = parent[k]
            return k

        for term in system.stored_energy:
            own = sorted(index[x] for x in term.free_symbols if x in index)
            for a in own:
                parent[root(a)] = root(own[0])
                for b in own:
                    terms_of.setdefault((a, b), []).append(term)
        entries = {pair: float(stable_diff(sympy.Add(*terms), symbols[pair[0]], symbols[pair[1]]).xreplace(point))
                   for pair, terms in terms_of.items()}
        rows = np.zeros(len(symbols))
        for (a, _), value in entries.items():
            rows[a] += abs(value)
        self.symbols, self.index = symbols, index
        self.storing = np.flatnonzero(rows > 0)
        diagonal = np.array([entries.get((k, k), 0.0) for k in self.storing])
        with np.errstate(divide="ignore"):
            self.scale = 1.0 / np.sqrt(np.abs(diagonal))  # Q of the rig's storages spans 6e-6 to 1e13: scaled, it is the identity
        position = {int(k): j for j, k in enumerate(self.storing)}
        groups: dict[int, list[int]] = {}
        for k in self.storing:
            groups.setdefault(root(int(k)), []).append(position[int(k)])
        self.blocks: list[tuple[np.ndarray, np.ndarray]] = []  # (positions in storing, scaled block of Q)
        self.block_of = np.zeros(len(self.storing), dtype=int)
        singular = []
        finite = bool(np.all(np.isfinite(self.scale)))
        for members in groups.values():
            members = np.array(sorted(members))
            states = self.storing[members]
            block = np.array([[entries.get((int(a), int(b)), 0.0) for b in states] for a in states])
            if finite:
                block = block * np.outer(self.scale[members], self.scale[members])
                singular.append(np.linalg.svd(block, compute_uv=False))
            self.block_of[members] = len(self.blocks)
            self.blocks.append((members, block))
        values = np.concatenate(singular) if singular else np.array([])
        self.regular = finite and values.size > 0 and (values.min() > 0 and values.max() / values.min() <= 1e12)

    def solve_quadratic(self, w: np.ndarray) -> float | None:
        """``w^T Q^-1 w`` for ``w`` over every state, None when ``w`` touches a state without a stored energy
        or ``Q`` (scaled to a unit diagonal) is singular."""
        outside = np.ones(len(self.symbols), dtype=bool)
        outside[self.storing] = False
        if np.any(w[outside] != 0):
            return None
        w = w[self.storing]
        if not w.size or not self.regular:
            return None
        scaled = w * self.scale
        total = 0.0
        for k in np.unique(self.block_of[np.flatnonzero(scaled)]):
            members, block = self.blocks[k]
            total += float(scaled[members] @ np.linalg.solve(block, scaled[members]))
        return total


def local_eigenvalue(system: SymbolicSystem, element, slope: float, point: dict,
                     hessian: StorageHessian | None = None) -> float | None:
    """The eigenvalue a resistor's slope makes with the storages it acts on: ``-b/m`` for a damping ``b`` on a
    mass, ``-g (1/C_1 + 1/C_2)`` for a conductance ``g`` between two chambers (``-g/C`` against a source).

    The resistor's port variable (the flow into a damping, the effort across a conductance) is ``w^T x``
    to first order, ``w = d(port)/dx``; its law acts back on the states through the junctions, which are
    power-conserving, so its part of the Jacobian is ``-slope Q^-1 w w^T`` with ``Q`` the Hessian of the
    stored energy ``H(x)`` (``diag(1/m, 1/C)`` for linear storages), and the one eigenvalue of that part
    is ``-slope w^T Q^-1 w``.  ``H`` counts every storage, so a mass merged into another (an inertia in
    derivative causality behind a transformer) is the merged inertia, ``m + J/l^2``.  None when the port
    variable depends on a state that stores no energy (an integrator) or ``Q`` (scaled to a unit diagonal)
    is singular there.  ``hessian``: ``Q`` at ``point`` made once for many resistors (made here if None).
    """
    hessian = StorageHessian(system, point) if hessian is None else hessian
    (bond,) = system.graph.bonds_of[element.name]
    port = (system.flows if element.law.output is LawOutput.EFFORT else system.efforts)[bond.index]
    w = np.zeros(len(hessian.symbols))
    for x in port.free_symbols:  # d(port)/dx is 0 for the states it does not name
        if x in hessian.index:
            w[hessian.index[x]] = float(stable_diff(port, x).xreplace(point))
    quadratic = hessian.solve_quadratic(w)
    return None if quadratic is None else float(-slope * quadratic)
