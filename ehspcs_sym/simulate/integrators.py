"""Ways to advance the plant between controller samples.

* the generated Radau IIA step (any model; in the C library);
* the exact zero-order-hold transition of a linear plant,
  ``x+ = Phi x + Gamma u`` with ``[[Phi, Gamma], [0, I]] = expm([[A, B], [0, 0]] h)``
  (scipy), computed once per parameter set; of an affine one
  (``dx/dt = A x + B u + c``, :mod:`~ehspcs_sym.simulate.affine`) the constant is
  one more input held at 1, ``x+ = Phi x + Gamma u + c_h`` with ``c_h`` the last
  column of ``expm([[A, B, c], [0, 0, 0]] h)`` (Van Loan), as exact as the rest;
* a reference for tests and benchmarks: CasADi's cvodes at tight tolerances over
  every sample interval, driven from Python with the Python controller.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import expm, matrix_balance

from ehspcs_sym.equations import SymbolicSystem
from ehspcs_sym.errors import EhspcsError
from ehspcs_sym.statespace import NumericStateSpace


MAX_DOUBLINGS = 36
"""Most squarings of a transition: beyond ``|M| h`` of about 7e10 after balancing the rounding of each
squaring compounds past what a double keeps.  Measured on the paper's 1 kN hold (0.05 s) with the chamber
compliance C_c1 lowered from 8.97e-14: the energy balance residual, 2e-12 of the input at 8 squarings,
is 4e-10 at 19 (C_c1 = 1e-16), 3.5e-6 at 32 (1e-20), 4e-5 at 38 (1e-22), 2e-2 at 45 (1e-24) and 1.4e-2
of the input with a third of the energy gone at 51 (1e-26)."""


class TransitionPrecisionError(EhspcsError, FloatingPointError):
    """A transition double precision cannot form: caught as an overflow where runs are prepared."""


def squaring_plan(generator: np.ndarray, h: float) -> tuple[float, int]:
    """``(tau, k)`` with ``h = tau * 2**k`` and ``|generator| tau <= 1/2``.

    Raises
    ------
    TransitionPrecisionError
        When ``k`` would exceed :data:`MAX_DOUBLINGS` (an extreme parameter value).
    """
    norm = float(np.abs(generator).sum(axis=1).max())
    if not np.isfinite(norm):
        raise TransitionPrecisionError("the transition's generator is not finite")
    doublings = max(0, int(np.ceil(np.log2(max(norm * h, 1e-300) / 0.5))))
    if doublings > MAX_DOUBLINGS:
        raise TransitionPrecisionError(f"the transition over {h:g} s would need {doublings} squarings (|M| h = {norm * h:.3g} "
                                       f"after balancing; at most {MAX_DOUBLINGS})")
    return h / 2**doublings, doublings


def augmented_generator(numeric: NumericStateSpace, constant: np.ndarray | None = None) -> np.ndarray:
    """``M = [[A, B], [0, 0]]``: the flow of ``z = [x; u]`` with the input held.

    With ``constant`` (the ``c`` of an affine model's ``dx/dt = A x + B u + c``)
    ``M = [[A, B, c], [0, 0, 0]]``, the flow of ``z = [x; u; 1]``: the constant
    is one more input, held at 1.
    """
    n, m = numeric.B.shape
    size = n + m + (constant is not None)
    generator = np.zeros((size, size))
    generator[:n, :n], generator[:n, n:n + m] = numeric.A, numeric.B
    if constant is not None:
        generator[:n, -1] = constant
    return generator


def balance(generator: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(D^-1 M D, d)``: LAPACK's balancing (powers of two, so exact) of a badly scaled generator.

    The EHSPCS mixes volumes of 1e-9 m^3 with momenta of 1e1 kg m/s: unbalanced,
    ``|M|`` is 1e10 against eigenvalues of 3e6, and scaling and squaring would
    need 23 squarings and lose seven digits; balanced it needs 10.
    """
    with np.errstate(invalid="ignore"):  # scipy casts its unused permutation output to int: harmless
        _, (scaling, _) = matrix_balance(generator, permute=False, separate=True)
    if not (np.isfinite(scaling).all() and (scaling > 0).all()):
        raise EhspcsError("the balancing of the zero-order-hold generator overflows at these values: "
                          "look for a parameter with an extreme value", advice=[("--integrator", ", or use --integrator radau")])
    return generator * scaling[None, :] / scaling[:, None], scaling


def held_transition(generator: np.ndarray, h: float) -> np.ndarray:
    """``expm(M h)`` of an augmented generator (:func:`augmented_generator`), its first rows ``[Phi, Gamma(, c_h)]``.

    ``expm`` of the balanced generator on a short step, squared ``k`` times:
    the same sequence the energy analysis uses, so the two agree to rounding.
    """
    balanced, scaling = balance(generator)
    tau, doublings = squaring_plan(balanced, h)
    transition = expm(balanced * tau)
    for _ in range(doublings):
        transition = transition @ transition
    return transition * scaling[:, None] / scaling[None, :]


def zero_order_hold(numeric: NumericStateSpace, h: float) -> tuple[np.ndarray, np.ndarray]:
    """``(Phi, Gamma)`` of the exact transition over one sample of length ``h`` (:func:`held_transition`)."""
    n = numeric.A.shape[0]
    transition = held_transition(augmented_generator(numeric), h)
    return transition[:n, :n].copy(), transition[:n, n:].copy()


def affine_hold(numeric: NumericStateSpace, constant: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(Phi, Gamma, c_h)`` of the exact transition ``x+ = Phi x + Gamma u + c_h`` of ``dx/dt = A x + B u + c``.

    The constant ``c`` is an input held at 1 over the sample, so
    ``c_h = integral_0^h exp(A s) ds c``, the last column of
    ``expm([[A, B, c], [0, 0, 0]] h)`` (Van Loan's block exponential, by
    :func:`held_transition`): exact like ``Phi`` and ``Gamma``, also where
    ``A`` is singular (a weight on a free mass: ``c_h`` grows as ``h^2``).
    """
    n, m = numeric.B.shape
    transition = held_transition(augmented_generator(numeric, np.asarray(constant, dtype=float)), h)
    return transition[:n, :n].copy(), transition[:n, n:n + m].copy(), transition[:n, -1].copy()


def cvodes_stepper(system: SymbolicSystem, h: float, rtol: float = 1e-12, atol: float = 1e-18):
    """``step(x, u) -> x(t + h)`` by CasADi's cvodes on the model's right-hand side (CasADi imported here, for
    the tests and benchmarks that ask for the reference: not by every run's import of this module)."""
    import casadi

    from ehspcs_sym.codegen.casadi_functions import casadi_functions

    rhs = casadi_functions(system, system.graph.name)[0]
    x = casadi.SX.sym("x", len(system.states))
    u = casadi.SX.sym("u", len(system.inputs))
    parameters = [system.graph.parameter_values[n] for n in system.parameters]
    ode = {"x": x, "p": u, "ode": rhs(x, u, parameters)}
    integrator = casadi.integrator("reference", "cvodes", ode, 0.0, h, {"reltol": rtol, "abstol": atol, "max_num_steps": 100000})

    def step(state: np.ndarray, held: np.ndarray) -> np.ndarray:
        return np.array(integrator(x0=state, p=held)["xf"]).ravel()

    return step
