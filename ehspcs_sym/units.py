"""Units and dimensions, with sympy.physics.units as the units system.

A unit string of a model file (``"Pa*s/m^3"``, ``"bar*s/L"``, ``"mm^2"``,
``"cm^3/rev"``) is read by a small grammar of its own -- a product of powers
of known units, nothing else -- and gives a :class:`Unit`: its exact scale
factor to SI (``1256 mm^2`` is ``1256 * 10**-6 m^2``), its :class:`Dimension`
(exponents of the SI base dimensions) and the coherent SI unit with the same
structure (``"mm^3/kPa"`` -> ``"m^3/Pa"``).  The factors are those of
sympy.physics.units (its quantities and its SI prefixes), written out as a
table so that reading a model does not import it; :func:`units_from_sympy`
derives the table from sympy.physics.units and a test keeps the two equal.

Grammar (whitespace is free between tokens)::

    unit     := power (("*" | "/" | "·") power)*      left to right: a/b*c = (a/b)*c
    power    := atom (("^" | "**") exponent)?
    atom     := NAME | "1" | "(" unit ")"
    exponent := ["-" | "+"] INTEGER | "(" ["-"] INTEGER ["/" INTEGER] ")"
    NAME     := a unit of UNITS, or an SI prefix followed by a unit that takes one

Names are case-sensitive.  The SI prefixes are Y Z E P T G M k h da d c m
u/µ/μ n p f a z y; a whole name that is a unit wins over a prefix split
(``min`` is the minute, ``cd`` the candela, ``Pa`` the pascal).  Inside a
unit string there are no model symbols and no functions: ``t`` is the tonne
(prefixes k, M, G only, so ``ft`` is not a femtotonne), ``min`` the minute
(``min(m, s)`` is refused), ``h`` the hour.  Angles are dimensionless: ``rad``
is 1, ``rev`` 2*pi, ``deg`` pi/180, ``rpm`` 2*pi/60 per second, while ``Hz``
is 1/s (a speed in revolutions per second is ``rev/s``).  The power of the
angle is kept beside the dimension (:attr:`Unit.angle`) so that a value per
revolution is told from one with no angle where the expected unit is known
(:func:`angle_problem`; docs/units.md, "Angles").  ``mohm`` is the
milliohm and ``Mohm`` the megaohm; ``Ω`` is U+03A9 or U+2126.
"""

from __future__ import annotations

import difflib
import math
import re
import sys
import unicodedata
from collections.abc import Mapping
from dataclasses import dataclass
from decimal import Decimal, InvalidOperation
from functools import lru_cache

import sympy

from ehspcs_sym.errors import ModelError

_BASE_ORDER = ("mass", "length", "time", "current", "temperature", "amount_of_substance", "luminous_intensity")
_ONE = sympy.Integer(1)
_BASE_SYMBOLS = {
    "mass": "kg", "length": "m", "time": "s", "current": "A", "temperature": "K",
    "amount_of_substance": "mol", "luminous_intensity": "cd",
}


OVERFLOW = "overflows the double range (|value| above 1.8e308)"
UNDERFLOW = "underflows the double range (a non-zero |value| below 2.2e-308, the smallest normal double)"


def range_problem(value: float | int | str | Decimal) -> str | None:
    """Why ``value`` is not 0 or a finite, normal double (a phrase after the value), or None.

    ``value`` is read exactly: the text ``"1e-400"`` (which ``float`` rounds
    to 0) underflows, ``"1e400"`` overflows, and a subnormal such as
    ``1e-310`` underflows too (its few bits of precision and the overflow of
    ``1/C`` make it no usable model value).  ``inf`` and ``nan`` are not finite.
    """
    try:
        exact = value if isinstance(value, Decimal) else Decimal(value)
    except (InvalidOperation, ValueError, TypeError):
        return "is not a number"
    if not exact.is_finite():
        return "is not finite"
    rounded = float(exact)
    if math.isinf(rounded):
        return OVERFLOW
    if exact != 0 and abs(rounded) < sys.float_info.min:
        return UNDERFLOW
    return None


@dataclass(frozen=True)
class Dimension:
    """Exponents of the SI base dimensions, e.g. pressure = mass length^-1 time^-2."""

    exponents: tuple[tuple[str, sympy.Rational], ...] = ()

    @staticmethod
    def of(quantity: sympy.Expr) -> "Dimension":
        """The dimension of a product of sympy units (numbers are dimensionless)."""
        from sympy.physics.units.systems.si import SI, dimsys_SI

        dependencies = dimsys_SI.get_dimensional_dependencies(SI.get_dimensional_expr(quantity))
        exponents = {}
        for base, exponent in dependencies.items():
            name = str(base.args[0]) if base.args else str(base)
            exponents[name] = exponents.get(name, 0) + sympy.nsimplify(exponent)
        return Dimension(tuple(sorted((k, v) for k, v in exponents.items() if v != 0 and k != "angle")))

    def __mul__(self, other: "Dimension") -> "Dimension":
        combined = dict(self.exponents)
        for name, exponent in other.exponents:
            combined[name] = combined.get(name, 0) + exponent
        return Dimension(tuple(sorted((k, v) for k, v in combined.items() if v != 0)))

    def __truediv__(self, other: "Dimension") -> "Dimension":
        return self * other**-1

    def __pow__(self, power) -> "Dimension":
        power = sympy.nsimplify(power)
        return Dimension(tuple((k, v * power) for k, v in self.exponents if v * power != 0))

    @property
    def dimensionless(self) -> bool:
        return not self.exponents

    def base_exponents(self) -> dict[str, sympy.Rational]:
        """``{"kg": 1, "m": -1, "s": -2}``: exponents by SI base unit symbol."""
        return {_BASE_SYMBOLS.get(name, name): exponent for name, exponent in self.exponents}

    def __str__(self) -> str:
        if not self.exponents:
            return "1"
        order = {name: i for i, name in enumerate(_BASE_ORDER)}
        parts = []
        for name, exponent in sorted(self.exponents, key=lambda item: order.get(item[0], 99)):
            symbol = _BASE_SYMBOLS.get(name, name)
            parts.append(symbol if exponent == 1 else f"{symbol}^{exponent}")
        return "*".join(parts)


DIMENSIONLESS = Dimension()


def _dimension(**exponents: int) -> Dimension:
    return Dimension(tuple(sorted((name, sympy.Integer(e)) for name, e in exponents.items())))


LENGTH, MASS, TIME, CURRENT = _dimension(length=1), _dimension(mass=1), _dimension(time=1), _dimension(current=1)
PRESSURE = _dimension(mass=1, length=-1, time=-2)
ENERGY = _dimension(mass=1, length=2, time=-2)
POWER = _dimension(mass=1, length=2, time=-3)
RESISTANCE = _dimension(mass=1, length=2, time=-3, current=-2)

_NAMED_SI = {
    PRESSURE: "Pa", _dimension(mass=1, length=1, time=-2): "N", ENERGY: "N*m", POWER: "W",
    _dimension(mass=1, length=2, time=-3, current=-1): "V", RESISTANCE: "Ohm",
    _dimension(mass=1, length=2, time=-2, current=-2): "H", _dimension(mass=1, length=2, time=-2, current=-1): "Wb",
    _dimension(time=1, current=1): "C", _dimension(mass=-1, length=-2, time=4, current=2): "F", CURRENT: "A",
    _dimension(mass=1, length=1, time=-1): "N*s", _dimension(mass=1, length=2, time=-1): "N*m*s",
    LENGTH: "m", _dimension(length=1, time=-1): "m/s", _dimension(length=1, time=-2): "m/s^2", MASS: "kg", TIME: "s",
    _dimension(length=3): "m^3", _dimension(length=3, time=-1): "m^3/s", _dimension(mass=-1, length=4, time=2): "m^3/Pa",
    _dimension(mass=1, length=-4, time=-1): "Pa*s/m^3", _dimension(mass=1, length=-4): "Pa*s^2/m^3",
    _dimension(mass=1, time=-2): "N/m", _dimension(mass=1, time=-1): "N*s/m", _dimension(time=-1): "1/s",
    DIMENSIONLESS: "1",
}
"""The name an FMU user expects of a coherent SI unit, by dimension (``Pa``, not ``kg*m^-1*s^-2``)."""

_NAMED_ANGLES = {(DIMENSIONLESS, 1): "rad", (_dimension(time=-1), 1): "rad/s", (_dimension(time=-2), 1): "rad/s^2",
                 (ENERGY, -1): "N*m/rad", (_dimension(mass=1, length=2, time=-1), -1): "N*m*s/rad"}


def named_unit(dimension: Dimension, angle: int = 0) -> str:
    """The coherent SI unit of ``dimension`` holding the plane angle to the power ``angle``, by the name an FMU
    user expects: ``Pa`` for a pressure, ``rad`` and ``rad/s`` for a shaft's angle and speed (SI writes ``1`` and
    ``1/s``: the angle is no dimension), else the base units (``kg*m^-4*s^-1``), with ``*rad^angle`` where an
    angle is not named."""
    if angle and (dimension, angle) in _NAMED_ANGLES:
        return _NAMED_ANGLES[(dimension, angle)]
    name = _NAMED_SI.get(dimension, str(dimension))
    if not angle:
        return name
    return f"{name}*rad" if angle == 1 else f"{name}/rad" if angle == -1 else f"{name}*rad^{angle}"


MAX_UNIT_LENGTH = 200
MAX_UNIT_EXPONENT = 12
MAX_UNIT_NESTING = 8

_ALL = "all"
_MULTIPLES = frozenset({"k", "M", "G"})

UNITS: Mapping[str, tuple[str, str, object]] = {
    # name: (its sympy.physics.units quantity, coherent SI unit, prefixes it takes)
    "m": ("meter", "m", _ALL), "g": ("gram", "kg", _ALL), "s": ("second", "s", _ALL),
    "A": ("ampere", "A", _ALL), "K": ("kelvin", "K", _ALL), "mol": ("mole", "mol", _ALL), "cd": ("candela", "cd", _ALL),
    "N": ("newton", "N", _ALL), "Pa": ("pascal", "Pa", _ALL), "J": ("joule", "J", _ALL), "W": ("watt", "W", _ALL),
    "V": ("volt", "V", _ALL), "ohm": ("ohm", "ohm", _ALL), "Ohm": ("ohm", "ohm", _ALL), "\u03a9": ("ohm", "ohm", _ALL),
    "\u2126": ("ohm", "ohm", _ALL),
    "H": ("henry", "H", _ALL), "F": ("farad", "F", _ALL), "C": ("coulomb", "C", _ALL), "S": ("siemens", "S", _ALL),
    "Wb": ("weber", "Wb", _ALL), "T": ("tesla", "T", _ALL), "Hz": ("hertz", "Hz", _ALL),
    "L": ("liter", "m^3", _ALL), "l": ("liter", "m^3", _ALL), "bar": ("bar", "Pa", _ALL),
    "t": ("tonne", "kg", _MULTIPLES),
    "rad": ("radian", "rad", _ALL), "deg": ("degree", "rad", frozenset()), "rev": ("2*pi*radian", "rad", frozenset()),
    "min": ("minute", "s", frozenset()), "h": ("hour", "s", frozenset()),
    "rpm": ("2*pi*radian/minute", "rad/s", _ALL),
}
"""The units a model file may name, with sympy's quantity, the coherent SI unit and the prefixes allowed."""

_FACTORS_AND_DIMENSIONS: Mapping[str, tuple[sympy.Expr, Dimension]] = {
    "m": (sympy.Integer(1), LENGTH), "g": (sympy.Rational(1, 1000), MASS), "s": (sympy.Integer(1), TIME),
    "A": (sympy.Integer(1), CURRENT), "K": (sympy.Integer(1), _dimension(temperature=1)),
    "mol": (sympy.Integer(1), _dimension(amount_of_substance=1)), "cd": (sympy.Integer(1), _dimension(luminous_intensity=1)),
    "N": (sympy.Integer(1), _dimension(mass=1, length=1, time=-2)), "Pa": (sympy.Integer(1), PRESSURE),
    "J": (sympy.Integer(1), ENERGY), "W": (sympy.Integer(1), POWER),
    "V": (sympy.Integer(1), _dimension(mass=1, length=2, time=-3, current=-1)),
    "ohm": (sympy.Integer(1), RESISTANCE), "Ohm": (sympy.Integer(1), RESISTANCE), "\u03a9": (sympy.Integer(1), RESISTANCE),
    "\u2126": (sympy.Integer(1), RESISTANCE),
    "H": (sympy.Integer(1), _dimension(mass=1, length=2, time=-2, current=-2)),
    "F": (sympy.Integer(1), _dimension(mass=-1, length=-2, time=4, current=2)),
    "C": (sympy.Integer(1), _dimension(current=1, time=1)),
    "S": (sympy.Integer(1), _dimension(mass=-1, length=-2, time=3, current=2)),
    "Wb": (sympy.Integer(1), _dimension(mass=1, length=2, time=-2, current=-1)),
    "T": (sympy.Integer(1), _dimension(mass=1, time=-2, current=-1)), "Hz": (sympy.Integer(1), _dimension(time=-1)),
    "L": (sympy.Rational(1, 1000), _dimension(length=3)), "l": (sympy.Rational(1, 1000), _dimension(length=3)),
    "bar": (sympy.Integer(100000), PRESSURE), "t": (sympy.Integer(1000), MASS),
    "rad": (sympy.Integer(1), DIMENSIONLESS), "deg": (sympy.pi / 180, DIMENSIONLESS), "rev": (2 * sympy.pi, DIMENSIONLESS),
    "min": (sympy.Integer(60), TIME), "h": (sympy.Integer(3600), TIME), "rpm": (sympy.pi / 30, _dimension(time=-1)),
}
"""Each unit's exact factor to SI and its dimension, written out so that loading a model does not import
sympy.physics.units (0.2 s); :func:`units_from_sympy` derives the same table from it, and a test keeps them equal."""

_PREFIX_EXPONENTS = {"Y": 24, "Z": 21, "E": 18, "P": 15, "T": 12, "G": 9, "M": 6, "k": 3, "h": 2, "da": 1,
                     "d": -1, "c": -2, "m": -3, "n": -9, "p": -12, "f": -15, "a": -18, "z": -21, "y": -24,
                     "u": -6, "\u00b5": -6, "\u03bc": -6}
SI_PREFIXES: Mapping[str, sympy.Rational] = {name: sympy.Rational(10) ** e for name, e in _PREFIX_EXPONENTS.items()}
"""SI prefixes (sympy's), with ``u``, ``µ`` (micro sign) and ``μ`` (Greek mu) for micro."""


def units_from_sympy() -> tuple[dict[str, tuple[sympy.Expr, Dimension]], dict[str, sympy.Rational]]:
    """The unit factors, dimensions and SI prefixes as sympy.physics.units gives them (the oracle of the written table)."""
    from sympy.physics import units as u
    from sympy.physics.units.prefixes import PREFIXES

    si_base = (u.kilogram, u.meter, u.second, u.ampere, u.kelvin, u.mole, u.candela, u.radian)
    ones = {quantity: _ONE for quantity in si_base}
    table = {}
    for name, (quantity_text, _, _) in UNITS.items():
        quantity = sympy.sympify(quantity_text, locals={"pi": sympy.pi, **{k: v for k, v in vars(u).items() if isinstance(v, sympy.Basic)}})
        factor = u.convert_to(quantity, list(si_base)).xreplace(ones)
        table[name] = (sympy.sympify(factor), Dimension.of(quantity))
    micro = sympy.nsimplify(PREFIXES["mu"].scale_factor)
    prefixes = {**{name: sympy.nsimplify(p.scale_factor) for name, p in PREFIXES.items() if name != "mu"},
                "u": micro, "\u00b5": micro, "\u03bc": micro}
    return table, prefixes

_HINTS = {
    "sec": "s", "secs": "s", "hr": "h", "hrs": "h", "hour": "h", "mins": "min", "minute": "min", "liter": "L",
    "litre": "L", "ltr": "L", "ohms": "ohm", "Ohms": "Ohm", "degree": "deg", "degrees": "deg", "radian": "rad", "rads": "rad",
    "tonne": "t", "ton": "t", "gram": "g", "meter": "m", "metre": "m", "newton": "N", "pascal": "Pa", "volt": "V",
    "amp": "A", "amps": "A", "watt": "W", "joule": "J", "henry": "H", "farad": "F", "kelvin": "K",
    "rps": "rev/s", "RPM": "rpm", "Nm": "N*m",
}
_NOT_SI = {
    "psi": "bar or kPa", "ft": "m", "in": "mm", "inch": "mm", "lb": "kg", "lbf": "N", "lbs": "kg", "gal": "L",
    "gpm": "L/min", "hp": "kW", "atm": "bar", "Torr": "Pa", "mmHg": "Pa", "degC": "K", "degF": "K", "kWh": "J",
    "Wh": "J", "oz": "g", "mph": "m/s", "kph": "m/s", "kgf": "N (1 kgf = 9.80665 N)", "kp": "N (1 kp = 9.80665 N)",
    "tf": "kN (1 tf = 9.80665 kN)",
}


@dataclass(frozen=True)
class BaseUnit:
    """One named unit: its exact factor to SI, its dimension and its coherent SI unit."""

    factor: sympy.Expr
    dimension: Dimension
    si: str
    angle: sympy.Rational = sympy.Integer(0)


ANGLE_EXPONENTS: Mapping[str, int] = {"rad": 1, "deg": 1, "rev": 1, "rpm": 1}
"""The power of the plane angle in each unit that carries one (``rpm`` is rev/min); every other unit has none.

The angle is no SI dimension (``rad`` is 1), so :class:`Dimension` leaves it out and the SI value of
``cm^3`` and ``cm^3/rad`` is the same number; the angle is kept beside it, as :attr:`Unit.angle`, only
to tell a quantity per revolution or per radian from one with no angle (:func:`angle_problem`)."""


@lru_cache(maxsize=1)
def _base_units() -> dict[str, BaseUnit]:
    """UNITS with their factors, dimensions and angles (built once, on first use)."""
    return {name: BaseUnit(*_FACTORS_AND_DIMENSIONS[name], si, sympy.Integer(ANGLE_EXPONENTS.get(name, 0)))
            for name, (_, si, _) in UNITS.items()}


def _prefixed(name: str) -> list[tuple[str, str]]:
    """Every (prefix, unit) split of ``name`` into an SI prefix and a unit that takes it."""
    splits = []
    for prefix in SI_PREFIXES:
        rest = name[len(prefix):]
        if name.startswith(prefix) and rest in UNITS:
            allowed = UNITS[rest][2]
            if allowed == _ALL or prefix in allowed:  # type: ignore[operator]
                splits.append((prefix, rest))
    return splits


def resolve_name(name: str) -> BaseUnit | None:
    """The unit a name denotes (a unit, or a prefix and a unit), or None."""
    bases = _base_units()
    if name in bases:
        return bases[name]
    splits = _prefixed(name)
    if not splits:
        return None
    prefix, rest = splits[0]
    base = bases[rest]
    return BaseUnit(SI_PREFIXES[prefix] * base.factor, base.dimension, base.si, base.angle)


_SUPERSCRIPTS = str.maketrans("\u2070\u00b9\u00b2\u00b3\u2074\u2075\u2076\u2077\u2078\u2079\u207b\u207a", "0123456789-+")
_SUPERSCRIPT_EXPONENT = re.compile("[\u207b\u207a]?[\u2070\u00b9\u00b2\u00b3\u2074-\u2079]+")
"""A Unicode superscript exponent (``²``, ``³``, ``⁻¹``): not in the grammar, which writes ``^2``."""


def ascii_exponents(text: str) -> str:
    """``text`` with each superscript exponent written in the grammar's form: ``mm²`` -> ``mm^2``, ``s⁻¹`` -> ``s^-1``.

    The grammar reads exponents after ``^`` or ``**`` only (one spelling for every
    unit string, which the JSON, the FMU and the C comments repeat as written);
    this is what its messages suggest for a superscript.
    """
    return _SUPERSCRIPT_EXPONENT.sub(lambda match: "^" + match.group().translate(_SUPERSCRIPTS), text)


_COMMON_PREFIXES = ("k", "M", "G", "m", "c", "u", "\u00b5", "\u03bc", "n")
"""The prefixes a unit in the wrong case is matched with (``KG``: ``kg``), not the rare ones (``As``: not ``as``)."""


def _suggestion(name: str) -> str:
    """A 'did you mean' for an unknown unit name, or the list of known units."""
    if (written := ascii_exponents(name)) != name:  # mm² is mm^2 (not mm, the nearest name)
        base = _SUPERSCRIPT_EXPONENT.sub("", name)
        if base and resolve_name(base) is not None:
            return f"did you mean {written!r}? an exponent is written with '^'"
        hint = _suggestion(base) if base else "a unit name comes first"
        return f"{hint}{' ' if hint.endswith('?') else '; '}an exponent is written with '^'"
    if (digits := re.fullmatch(r"(.*\D)(\d+)", name)) and resolve_name(digits[1]) is not None:  # mm2: mm^2
        return f"did you mean {digits[1] + '^' + digits[2]!r}? an exponent is written with '^'"
    if name in ("cc", "ccm"):  # a datasheet's "8 cc" of a pump is per revolution
        return "did you mean 'cm^3/rev' (a displacement, per revolution) or 'cm^3' (a volume)?"
    if name in _HINTS:
        return f"did you mean {_HINTS[name]!r}?"
    if name in _NOT_SI:
        return f"not supported: give the value in {_NOT_SI[name]}"
    candidates = list(UNITS) + [p + n for n, (_, _, allowed) in UNITS.items() for p in SI_PREFIXES
                                if allowed == _ALL or p in allowed]  # type: ignore[operator]
    shown: dict[str, str] = {}  # one of each that looks the same: Ω (U+03A9) and Ω (U+2126), µ and μ
    candidates = [shown.setdefault(unicodedata.normalize("NFKC", c), c) for c in candidates
                  if unicodedata.normalize("NFKC", c) not in shown]
    if name in SI_PREFIXES:  # k, da: a prefix alone
        return f"{name!r} is an SI prefix: write it before a unit ({name}N, {name}Pa)"
    common = [c for c in candidates if c in UNITS or any(c.startswith(p) and c[len(p):] in UNITS for p in _COMMON_PREFIXES)]
    if cased := [c for c in common if c.lower() == name.lower()][:3]:  # Kg, KG: kg, not K*g (As: A*s, not as)
        return "did you mean " + " or ".join(repr(c) for c in cased) + "?"
    for k in range(1, len(name)):
        if resolve_name(name[:k]) is not None and resolve_name(name[k:]) is not None:
            return f"did you mean {name[:k] + '*' + name[k:]!r}?"
    close = difflib.get_close_matches(name, candidates, n=3, cutoff=0.6)
    if close:
        return "did you mean " + " or ".join(repr(c) for c in close) + "?"
    return f"known units: {', '.join(name for name in UNITS if name != chr(0x2126))}, with SI prefixes"


@dataclass(frozen=True)
class Unit:
    """A parsed unit string.

    Attributes
    ----------
    text
        The unit as written.
    factor
        Exact scale to SI: a value ``v`` in this unit is ``factor * v`` in ``si``.
    dimension
        Its SI base dimension.
    si
        The coherent SI unit of the same structure (``"bar*s/L"`` -> ``"Pa*s/m^3"``).
    angle
        The power of the plane angle in it (``cm^3/rev``: -1, ``rpm``: 1, ``cm^3`` and ``Hz``: 0),
        which :attr:`dimension` leaves out (see :data:`ANGLE_EXPONENTS`).
    """

    text: str
    factor: sympy.Expr
    dimension: Dimension
    si: str
    angle: sympy.Rational = sympy.Integer(0)

    @property
    def scale(self) -> float:
        """``factor`` as a double."""
        return float(self.factor)

    def to_si(self, value: float) -> float:
        """``value`` (in this unit) in SI.

        Raises
        ------
        ModelError
            When the SI value is not a finite, normal double, or is 0 for a value that is not.
        """
        if (why := range_problem(value)) is not None:
            raise ModelError(f"value {value!r} {self.text} {why}")
        si_value = float(value) * self.scale
        why = OVERFLOW if math.isinf(si_value) else range_problem(si_value)
        if why is None and si_value == 0 and float(value) != 0:  # 1e-290 yN*s/Ym is 1e-386: not the 0 of a model
            why = UNDERFLOW
        if why is not None:
            raise ModelError(f"value {value!r} {self.text} is {si_value!r} in SI, which {why}")
        return si_value


class UnitSyntaxError(ValueError):
    """A unit string outside the grammar; the message says why."""


_TOKEN = re.compile(
    r"\s*(?:(?P<pow>\*\*|\^)|(?P<mul>[*\u00b7\u22c5])|(?P<div>/)|(?P<open>\()|(?P<close>\))|"
    r"(?P<number>[0-9]+(?:\.[0-9]*)?(?:[eE][-+]?[0-9]+)?)|(?P<name>[^\W\d]\w*)|(?P<sign>[-+])|(?P<other>\S))"
)
_ATOM, _POWER, _PRODUCT = 0, 1, 2


@dataclass(frozen=True)
class _Value:
    """A parsed piece: factor, dimension, SI text, its precedence, and whether the SI text differs."""

    factor: sympy.Expr
    dimension: Dimension
    si: str
    precedence: int
    changed: bool
    magnitude: sympy.Rational = _ONE
    angle: sympy.Rational = sympy.Integer(0)


class _UnitParser:
    """Recursive descent over the tokens of one unit string."""

    def __init__(self, text: str):
        self.text = text
        self.tokens = []
        for match in _TOKEN.finditer(text):
            kind = match.lastgroup
            self.tokens.append((kind, match.group(kind)))
        self.position = 0

    def peek(self) -> tuple[str | None, str]:
        return self.tokens[self.position] if self.position < len(self.tokens) else (None, "")

    def take(self) -> tuple[str | None, str]:
        token = self.peek()
        self.position += 1
        return token

    def parse(self) -> _Value:
        if not self.tokens:
            raise UnitSyntaxError("empty unit")
        value = self.product(0)
        kind, token = self.peek()
        if kind is not None:
            raise self.unexpected(kind, token)
        return value

    def unexpected(self, kind: str | None, token: str) -> UnitSyntaxError:
        if kind is None:
            return UnitSyntaxError("cannot parse: it ends too early")
        if kind == "sign":
            return UnitSyntaxError(f"{token!r} is not allowed: a unit is a product of powers of units, e.g. 'N*m/s^2'")
        if kind == "name":
            return UnitSyntaxError(f"cannot parse: {token!r} follows without an operator (write '*' between units)")
        if token == ".":  # kg.m, N.m: the product is '*'
            starred = self.text.replace(".", "*")
            try:
                _UnitParser(starred).parse()
            except UnitSyntaxError:
                return UnitSyntaxError("cannot parse: unexpected '.' (a product is written with '*')")
            return UnitSyntaxError(f"cannot parse: unexpected '.' (did you mean {starred!r}? a product is written with '*')")
        if token == "\u00b0":  # °C, °F, °
            if re.search("\u00b0\\s*[CF]", self.text):
                return UnitSyntaxError("a temperature in degrees Celsius or Fahrenheit is not supported: "
                                       "give the value in K (a temperature difference of 1 degC is 1 K)")
            return UnitSyntaxError(f"cannot parse: unexpected '\u00b0' (an angle in degrees is written 'deg', "
                                   f"e.g. {self.text.replace(chr(176), 'deg')!r})")
        if (written := ascii_exponents(self.text)) != self.text:  # s⁻¹: the superscript minus is not a name
            return UnitSyntaxError(f"cannot parse: unexpected {token!r} (did you mean {written!r}? an exponent is "
                                   "written with '^')")
        return UnitSyntaxError(f"cannot parse: unexpected {token!r}")

    def product(self, depth: int) -> _Value:
        value = self.power(depth)
        terms = [value]
        while self.peek()[0] in ("mul", "div"):
            kind, token = self.take()
            term = self.power(depth)
            if kind == "div":
                wrapped = f"({term.si})" if term.precedence == _PRODUCT else term.si
                value = _Value(value.factor / term.factor, value.dimension / term.dimension, f"{value.si}/{wrapped}",
                               _PRODUCT, value.changed or term.changed, max(value.magnitude, term.magnitude),
                               value.angle - term.angle)
            else:
                value = _Value(value.factor * term.factor, value.dimension * term.dimension, f"{value.si}*{term.si}",
                               _PRODUCT, value.changed or term.changed, max(value.magnitude, term.magnitude),
                               value.angle + term.angle)
            terms.append(term)
        return value

    def power(self, depth: int) -> _Value:
        base = self.atom(depth)
        if self.peek()[0] != "pow":
            return base
        self.take()
        exponent = self.exponent()
        if base.dimension.dimensionless and base.factor == 1 and base.si == "1":
            raise UnitSyntaxError("cannot raise the number 1 to a power")
        text = base.si if base.precedence == _ATOM else f"({base.si})"
        shown = str(exponent) if exponent.is_Integer and exponent > 0 else f"({exponent})"
        magnitude = base.magnitude * abs(exponent)
        if magnitude > MAX_UNIT_EXPONENT:
            raise UnitSyntaxError(f"nested exponents multiply to {magnitude}, more than {MAX_UNIT_EXPONENT}")
        return _Value(base.factor**exponent, base.dimension**exponent, f"{text}^{shown}", _POWER, base.changed, magnitude,
                      base.angle * exponent)

    def exponent(self) -> sympy.Rational:
        parenthesised = self.peek()[0] == "open"
        if parenthesised:
            self.take()
        sign = 1
        if self.peek()[0] == "sign":
            sign = -1 if self.take()[1] == "-" else 1
        numerator, denominator = self.integer(), 1
        if parenthesised:
            if self.peek()[0] == "div":
                self.take()
                denominator = self.integer()
            if self.take()[0] != "close":
                raise UnitSyntaxError("an exponent in parentheses is an integer or a fraction, e.g. m^(1/2)")
        if denominator == 0:
            raise UnitSyntaxError("an exponent divides by zero")
        value = sympy.Rational(sign * numerator, denominator)  # in lowest terms: m^(26/13) is m^2
        written = f"{'-' if sign < 0 else ''}{numerator}" + (f"/{denominator}" if parenthesised and denominator != 1 else "")
        shown = written if written == str(value) else f"{written} (= {value})"
        if abs(value) > MAX_UNIT_EXPONENT:
            raise UnitSyntaxError(f"exponent {shown} is larger than {MAX_UNIT_EXPONENT}")
        if value.q > MAX_UNIT_EXPONENT:
            raise UnitSyntaxError(f"exponent {shown} has a denominator larger than {MAX_UNIT_EXPONENT}")
        return value

    def integer(self) -> int:
        kind, token = self.take()
        if kind is None:
            raise UnitSyntaxError("cannot parse: the exponent is missing")
        if kind != "number" or not token.isdigit():
            shown = token or "nothing"
            raise UnitSyntaxError(f"an exponent must be an integer or a fraction like (1/2), got {shown!r}")
        return int(token)  # at most MAX_UNIT_LENGTH digits: 00000000000002 is 2

    def atom(self, depth: int) -> _Value:
        if depth > MAX_UNIT_NESTING:
            raise UnitSyntaxError(f"parentheses nested deeper than {MAX_UNIT_NESTING} levels")
        kind, token = self.take()
        if kind == "open":
            inner = self.product(depth + 1)
            if self.take()[0] != "close":
                raise UnitSyntaxError("cannot parse: a '(' is not closed")
            return _Value(inner.factor, inner.dimension, f"({inner.si})", _ATOM, inner.changed, inner.magnitude, inner.angle)
        if kind == "number":
            if token != "1":
                raise UnitSyntaxError(
                    f"the number {token} is not a unit (give the scale in the value; only 1 stands alone, as in '1/s')"
                )
            return _Value(_ONE, DIMENSIONLESS, "1", _ATOM, False)
        if kind == "name":
            if self.peek()[0] == "open":
                raise UnitSyntaxError(f"{token}(...) is a function call, and a unit has no functions")
            base = resolve_name(token)
            if base is None:
                if token in ("r", "U") and re.fullmatch(r"\s*[rU]\s*/\s*min\s*", self.text):  # r/min, U/min
                    raise UnitSyntaxError(f"unknown name {token!r} (did you mean 'rev/min' or 'rpm'?)")
                if token in ("cc", "ccm") and re.search(r"rev|rad|deg", self.text):  # cc/rev: the angle is there
                    raise UnitSyntaxError(f"unknown name {token!r} (did you mean 'cm^3'? 'cc' is the cm^3)")
                raise UnitSyntaxError(f"unknown name {token!r} ({_suggestion(token)})")
            precedence = _PRODUCT if ("*" in base.si or "/" in base.si) else (_POWER if "^" in base.si else _ATOM)
            return _Value(base.factor, base.dimension, base.si, precedence, base.si != token, _ONE, base.angle)
        raise self.unexpected(kind, token)


def parse_unit_text(text: object) -> Unit:
    """Parse a unit string into a :class:`Unit` (factor, dimension, SI unit).

    Raises
    ------
    ModelError
        With a one-line reason naming the unit: not a string, outside the
        grammar, an unknown name (with a suggestion), or an out-of-range factor.
    """
    if not isinstance(text, str) or not text.strip():
        raise ModelError(f"unit {str(text)[:40]!r} is not a unit string")
    if len(text) > MAX_UNIT_LENGTH:
        raise ModelError(f"unit {text[:20]!r}... is longer than {MAX_UNIT_LENGTH} characters")
    return _parse_cached(text)


@lru_cache(maxsize=1024)
def _parse_cached(text: str) -> Unit:
    try:
        value = _UnitParser(text).parse()
    except UnitSyntaxError as exc:
        raise ModelError(f"unit {text!r}: {exc}") from None
    scale = float(value.factor)
    if not (1e-300 < scale < 1e300):
        raise ModelError(f"unit {text!r}: its scale factor to SI, {scale:g}, is out of range")
    as_written = text.strip()
    return Unit(text, value.factor, value.dimension, value.si if value.changed or not as_written.isascii() else as_written,
                value.angle)


def parse_unit(text: str | None) -> Dimension | None:
    """The dimension of a unit string, or None when no unit is given.

    Raises
    ------
    ModelError
        With a one-line reason, for a unit it cannot parse or does not know.
    """
    if text is None:
        return None
    return parse_unit_text(text).dimension


def si_unit(text: str | None) -> str | None:
    """The coherent SI unit of a unit string (``"mm^2"`` -> ``"m^2"``), None for no unit."""
    return None if text is None else parse_unit_text(text).si


class UnknownUnit(ValueError):
    """A symbol of the expression has no unit (already reported where it is declared)."""


def _zero(expression) -> bool:
    """A literal 0, which has the dimension of whatever it is compared with or taken the larger of."""
    return bool(expression.is_Number) and expression == 0


def dimension_of(expression: sympy.Expr, symbols: Mapping[sympy.Symbol, Dimension]) -> Dimension:
    """The dimension of an expression whose symbols have known dimensions.

    Raises
    ------
    ValueError
        Naming the first sum whose terms differ, or a function of a
        dimensioned argument.
    """
    if expression.is_Symbol:
        if expression not in symbols:
            raise UnknownUnit(f"{expression} has no unit")
        return symbols[expression]
    if expression.is_Number:
        return DIMENSIONLESS
    if expression.is_Add:
        dimensions = [dimension_of(term, symbols) for term in expression.args]
        for term, dimension in zip(expression.args[1:], dimensions[1:]):
            if dimension != dimensions[0]:
                raise ValueError(f"terms {expression.args[0]} [{dimensions[0]}] and {term} [{dimension}] differ")
        return dimensions[0]
    if expression.is_Mul:
        result = DIMENSIONLESS
        for factor in expression.args:
            result = result * dimension_of(factor, symbols)
        return result
    if expression.is_Pow:
        base, exponent = expression.args
        if not exponent.is_Number:
            if not dimension_of(base, symbols).dimensionless:
                raise ValueError(f"{expression}: a dimensioned base with a symbolic exponent")
            return DIMENSIONLESS
        return dimension_of(base, symbols) ** exponent
    if isinstance(expression, (sympy.Abs, sympy.Min, sympy.Max)):  # max(x - d, 0): a 0 has every dimension
        dimensions = {dimension_of(a, symbols) for a in expression.args if not _zero(a)}
        if len(dimensions) > 1:
            raise ValueError(f"{expression}: arguments differ in dimension")
        return dimensions.pop() if dimensions else DIMENSIONLESS
    if expression.is_Relational:  # d - x >= 0: its sides agree, and it is a truth value
        if len({dimension_of(a, symbols) for a in expression.args if not _zero(a)}) > 1:
            raise ValueError(f"{expression}: its sides differ in dimension")
        return DIMENSIONLESS
    if isinstance(expression, sympy.Piecewise):
        dimensions = set()
        for value, condition in expression.args:
            dimension_of(condition, symbols)
            if not _zero(value):
                dimensions.add(dimension_of(value, symbols))
        if len(dimensions) > 1:
            raise ValueError(f"{expression}: its pieces differ in dimension")
        return dimensions.pop() if dimensions else DIMENSIONLESS
    if isinstance(expression, sympy.sign):
        dimension_of(expression.args[0], symbols)
        return DIMENSIONLESS
    for argument in expression.args:
        if not dimension_of(argument, symbols).dimensionless:
            raise ValueError(f"{expression}: the argument of {expression.func.__name__} must be dimensionless")
    return DIMENSIONLESS


def _angle_power(power: sympy.Rational) -> str:
    return "no angle" if power == 0 else ("rad" if power == 1 else f"rad^{power}")


def _with_angle(text: str, power: int) -> list[str]:
    """``text`` with the angle ``power`` (1 or -1) written in, per revolution first: ``cm^3`` -> ``cm^3/rev``."""
    if power == -1:
        return [f"{text}/rev", f"{text}/rad"]
    bare = text.strip()
    if bare == "Hz":
        return ["rev/s", "rad/s"]
    if bare.startswith("1/"):
        return [f"rev{bare[1:]}", f"rad{bare[1:]}"]
    if (inverse := re.fullmatch(r"([^\W\d]\w*)\s*(?:\^|\*\*)\s*(?:-1|\(-1\))", bare)):
        return [f"rev/{inverse[1]}", f"rad/{inverse[1]}"]
    return [f"rev*{bare}", f"rad*{bare}"]


_CLOCK_TIMES = {"min": "minute", "h": "hour", "Hz": "hertz"}
"""The time units a speed is written per without its revolution (``1/min``, ``Hz``): not SI's second."""


def _clock_time(text: str) -> str | None:
    """The minute, hour or hertz that ``text`` names (``V*min``, ``V/(1/min)``, ``V/kHz``), or None."""
    for name in re.findall(r"[^\W\d_]+", text):
        for unit in [name] + [rest for _, rest in _prefixed(name)]:
            if unit in _CLOCK_TIMES and (unit == name or unit == "Hz"):
                return _CLOCK_TIMES[unit]
    return None


def clock_problem(text: str, expected: str, what: str) -> str | None:
    """Why ``text``, holding no angle, is a constant per speed written without its revolution, or None.

    A shaft's damping in ``N*m*min`` or ``N*m/Hz`` is a torque per speed in ``1/min`` or ``Hz``: 2*pi off
    if ``N*m/rpm`` was meant, as a back-EMF constant in ``V*min`` is (:func:`angle_problem`).  ``expected``
    is the unit per radian (``N*m*s/rad``).
    """
    if parse_unit_text(text).angle != 0 or (clock := _clock_time(text)) is None:
        return None
    written = " or ".join(repr(option) for option in _with_angle(text, -1))
    return (f"{text!r} holds the {clock} but no angle (a speed in 1/min or Hz without its revolution, 2*pi off); "
            f"{what} is per revolution or per radian ({expected}): write {written}")


def angle_problem(text: str, expected: str, what: str, accepted: tuple[int, ...] | None = None) -> str | None:
    """Why the unit ``text`` does not hold the angle a quantity of unit ``expected`` holds, or None.

    The angle is dimensionless in SI, so ``cm^3`` and ``cm^3/rad`` have the same dimension and SI value,
    and a datasheet's "8 cc" (per revolution) given as ``cm^3`` where ``m^3/rad`` is expected would be
    2*pi too large; the angle power of each (:attr:`Unit.angle`) tells them apart.

    Parameters
    ----------
    text
        The unit as written (it must parse, and have the dimension of ``expected``).
    expected
        The unit the quantity is declared in (``"m^3/rad"``, ``"rad/s"``, ``"1"``).
    what
        What the quantity is, for the message (``"D_p, the displacement"``).
    accepted
        The angle powers allowed (``(0, -1)`` for a motor constant, N*m/A or V*s/rad); by default
        that of ``expected``.

    Returns
    -------
    str or None
        A phrase after ``NAME: `` in a one-line message, saying what to write.
    """
    given = parse_unit_text(text).angle
    wanted = tuple(accepted) if accepted is not None else (int(parse_unit_text(expected).angle),)
    if given == 0 and 0 in wanted and -1 in wanted and (clock := _clock_time(text)) is not None:
        written = " or ".join(repr(option) for option in _with_angle(text, -1))
        return (f"{text!r} holds the {clock} but no angle (a speed in 1/min or Hz without its revolution, 2*pi "
                f"off); {what} ({expected}) as a back-EMF constant is per revolution or per radian "
                f"(V/rpm = V*min/rev, V*s/rad): write {written}")
    if given in wanted:
        return None
    if given == 0 and len(wanted) == 1 and wanted[0] in (1, -1):
        written = " or ".join(repr(option) for option in _with_angle(text, wanted[0]))
        kind = "per revolution or per radian" if wanted[0] == -1 else "in revolutions or radians"
        return f"{text!r} has no angle; {what} is {kind} ({expected}): write {written}"
    if wanted == (0,):
        return (f"{text!r} holds an angle ({_angle_power(given)}), but {what} has none ({expected}): "
                "write its unit without rad, rev, deg or rpm")
    shown = " or ".join(_angle_power(sympy.Integer(w)) for w in wanted)
    return f"{text!r} holds {_angle_power(given)}, but {what} ({expected}) holds {shown}"
