"""Quantities at the schema boundary: parse ``"<number> <unit>"`` with pint, check the
dimension, return SI floats (CONTRACT §1).

``Q(STIFFNESS_PER_LENGTH)`` is an annotated ``float`` type for pydantic: it accepts a JSON
number (taken as SI) or a unit string, rejects NaN and infinities, and converts to the
SI base unit of its dimension. A wrong dimension is an error naming both dimensions.

pint is imported on first use (``ureg``, :func:`registry`): the factor of a unit to its
SI unit, once pint has given it, is kept on disk beside pint's cache
(:func:`_table_path`), so a run whose units have all been read before does not import
pint at all (issue 11, start-up: importing pint and loading its registry cost ~0.35 s
of CPU at every start).
"""

from __future__ import annotations

import hashlib
import importlib.util
import json
import math
import os
import re
from dataclasses import dataclass
from functools import cache, lru_cache
from pathlib import Path
from typing import Annotated, Any

from pydantic import BeforeValidator, Field, WithJsonSchema


def _registry() -> Any:
    """pint's unit registry, its parsed definition files cached on disk (pint's
    ``cache_folder``: ``RAILVIB_UNITS_CACHE``, default ``:auto:``, the user's cache
    directory; empty for none). Parsing the definitions costs ~0.3-0.5 s of CPU at every
    start, reading the cache ~0.03 s (issue 11, start-up); an unusable folder falls back
    to parsing."""
    import pint

    folder = os.environ.get("RAILVIB_UNITS_CACHE", ":auto:")
    if folder:
        try:
            return pint.UnitRegistry(cache_folder=folder)
        except (OSError, ValueError, RuntimeError):
            pass
    return pint.UnitRegistry()


@cache
def registry() -> Any:
    """pint's unit registry (:func:`_registry`), built on first use."""
    return _registry()


def __getattr__(name: str) -> Any:
    """``ureg``: pint's registry, imported and built when first asked for."""
    if name == "ureg":
        return registry()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


#: the table of factors on disk: its format; a change of pint (its definitions file or
#: its code) starts a new table
_TABLE_FORMAT = 1


def _table_path() -> Path | None:
    """The file of unit factors pint gave before (``RAILVIB_UNITS_CACHE``'s folder, by
    default ``railvib`` in the user's cache directory; none when that is empty or pint
    is not installed). Its name carries a digest of the installed pint's definitions
    file and module (path, size, modification time)."""
    folder = os.environ.get("RAILVIB_UNITS_CACHE", ":auto:")
    spec = importlib.util.find_spec("pint")
    if not folder or spec is None or spec.origin is None:
        return None
    if folder == ":auto:":
        base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "railvib"
    else:
        base = Path(folder)
    origin = Path(spec.origin)
    key = [str(_TABLE_FORMAT)]
    for path in (origin, origin.parent / "default_en.txt"):
        try:
            st = path.stat()
        except OSError:
            return None
        key.append(f"{path}:{st.st_size}:{st.st_mtime_ns}")
    digest = hashlib.sha1("|".join(key).encode()).hexdigest()[:16]
    return base / f"units-{digest}.json"


@cache
def _table() -> dict[str, float]:
    """The factors on disk (:func:`_table_path`), ``"unit|si_unit"`` to the factor;
    empty when there are none or they cannot be read."""
    path = _table_path()
    if path is None:
        return {}
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError):
        return {}
    if not isinstance(data, dict):
        return {}
    return {k: float(v) for k, v in data.items() if isinstance(v, float)}


def _remember(key: str, factor: float) -> None:
    """Add a factor pint gave to the table and write it (atomically; a folder that
    cannot be written only costs pint's parse again next time)."""
    table = _table()
    table[key] = factor
    path = _table_path()
    if path is None:
        return
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(f"{path.name}.{os.getpid()}.tmp")
        tmp.write_text(json.dumps(table, sort_keys=True))
        os.replace(tmp, path)
    except OSError:
        pass


@dataclass(frozen=True)
class Dimension:
    """A physical dimension with its SI unit (as written in the contract) and a name."""

    name: str
    si_unit: str

    @property
    def dimensionality(self) -> Any:
        return _dimensionality(self.si_unit)


@cache
def _dimensionality(unit: str) -> Any:
    return registry().Quantity(1.0, unit).dimensionality


LENGTH = Dimension("length", "m")
AREA = Dimension("area", "m^2")
SECOND_MOMENT = Dimension("second moment of area", "m^4")
MASS = Dimension("mass", "kg")
MASS_PER_LENGTH = Dimension("mass per unit length", "kg/m")
DENSITY = Dimension("density", "kg/m^3")
INERTIA = Dimension("mass moment of inertia", "kg*m^2")
SPEED = Dimension("speed", "m/s")
FORCE = Dimension("force", "N")
STIFFNESS = Dimension("stiffness", "N/m")
STIFFNESS_PER_LENGTH = Dimension("stiffness per unit length", "N/m^2")
DAMPING = Dimension("viscous damping", "N*s/m")
DAMPING_PER_LENGTH = Dimension("viscous damping per unit length", "N*s/m^2")
MODULUS = Dimension("elastic modulus", "Pa")
BENDING_STIFFNESS = Dimension("bending stiffness", "N*m^2")
FREQUENCY = Dimension("frequency", "Hz")
TIME = Dimension("time", "s")
HERTZ_CONSTANT = Dimension("Hertz contact constant", "N/m^1.5")


class QuantityError(ValueError):
    """A quantity that cannot be read, or has the wrong dimension."""


def _format_dim(dimensionality: Any) -> str:
    text = str(dimensionality)
    return "dimensionless" if text == "dimensionless" else text


#: the longest quantity string; pint never sees a longer one (issue 13, item 8)
MAX_QUANTITY_CHARS = 64
_NUMBER = r"[+-]?(?:\d{1,20}(?:\.\d{0,20})?|\.\d{1,20})(?:[eE][+-]?\d{1,3})?"
_FACTOR = r"[A-Za-z\u00b5\u03bc\u00b0\u2126]{1,12}(?:(?:\^|\*\*)[+-]?\d{1,2}(?:\.\d{1,3})?)?"
#: "<number> <unit>": a plain number, then unit names with small exponents joined by
#: "*", "/" or "·" (no arithmetic on numbers: "7**7**8 m" is refused, not evaluated)
_UNIT = rf"{_FACTOR}(?:\s*[*/\u00b7]\s*{_FACTOR})*"
#: the same grammar as a JSON Schema ``pattern`` (ECMA-262: no named groups)
QUANTITY_PATTERN = rf"^\s*{_NUMBER}\s*(?:{_UNIT})?\s*$"
QUANTITY = re.compile(
    rf"\s*(?P<number>{_NUMBER})\s*(?P<unit>{_FACTOR}(?:\s*[*/\u00b7]\s*{_FACTOR})*)?\s*"
)


def _as_float(value: int | float, what: str) -> float:
    try:
        return float(value)
    except OverflowError:
        raise QuantityError(f"a {what} must be finite, got a number too large") from None


def _parse_quantity(value: str, dimension: Dimension) -> float:
    """``"<number> <unit>"`` as an SI float, read with :data:`QUANTITY` before pint."""
    example = f"e.g. '1.5 {dimension.si_unit}'"
    if len(value) > MAX_QUANTITY_CHARS:
        raise QuantityError(f"a {dimension.name} string is at most {MAX_QUANTITY_CHARS} "
                            f"characters ({example})")  # fmt: skip
    match = QUANTITY.fullmatch(value)
    if match is None:
        starts_with_number = re.match(rf"\s*{_NUMBER}", value) is not None
        need = "a unit of names and exponents" if starts_with_number else "a number first"
        raise QuantityError(
            f"cannot read {value!r} as a {dimension.name}: a quantity is a number, then "
            f"a unit ({need}; write a number in {dimension.si_unit} or {example})"
        )
    magnitude = float(match["number"])
    unit = (match["unit"] or "").replace("\u00b7", "*")
    known = _table().get(f"{unit}|{dimension.si_unit}")
    if known is not None:  # pint's factor of an earlier run: same dimension
        return magnitude * known
    try:
        dimensionality, factor = _conversion(unit, dimension.si_unit)
    except Exception as exc:  # pint raises many kinds for an unknown unit
        raise QuantityError(
            f"cannot read {value!r} as a {dimension.name}: unknown unit {unit!r} ({example})"
        ) from exc
    if dimensionality != dimension.dimensionality:
        raise QuantityError(
            f"{value!r} has dimension {_format_dim(dimensionality)} but a "
            f"{dimension.name} ({dimension.si_unit}) has dimension "
            f"{_format_dim(dimension.dimensionality)}"
        )
    if math.isfinite(factor):
        _remember(f"{unit}|{dimension.si_unit}", factor)
    return magnitude * factor


@lru_cache(maxsize=4096)
def _conversion(unit: str, si_unit: str) -> tuple[Any, float]:
    """The dimensionality of ``unit`` and its factor to ``si_unit`` (when they agree).

    Every unit of the schema is multiplicative, so converting the factor once is exact;
    pint's parse and conversion of one unit cost ~1 ms, which dominated validation."""
    q = registry().Quantity(1.0, unit)
    if q.dimensionality != _dimensionality(si_unit):
        return q.dimensionality, math.nan
    return q.dimensionality, float(q.to(si_unit).magnitude)


def to_si(value: Any, dimension: Dimension) -> float:
    """``value`` (number in SI, or ``"<number> <unit>"``) as a finite SI float."""
    if isinstance(value, bool):
        raise QuantityError(f"expected a {dimension.name}, got a boolean")
    if isinstance(value, int | float):
        number = _as_float(value, dimension.name)
    elif isinstance(value, str):
        number = _parse_quantity(value, dimension)
    else:
        raise QuantityError(
            f"expected a {dimension.name} as a number in {dimension.si_unit} or a unit string"
        )
    if not math.isfinite(number):
        raise QuantityError(f"a {dimension.name} must be finite, got {value!r}")
    return number


def _finite_number(value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise QuantityError("expected a plain number")
    number = _as_float(value, "number")
    if not math.isfinite(number):
        raise QuantityError(f"must be finite, got {value!r}")
    return number


_JSON_BOUNDS = {"gt": "exclusiveMinimum", "ge": "minimum", "lt": "exclusiveMaximum",
                "le": "maximum"}  # fmt: skip


def _json_bounds(constraints: dict[str, Any]) -> dict[str, float]:
    """Pydantic numeric bounds as JSON Schema keywords (the SI number's own bounds)."""
    return {_JSON_BOUNDS[k]: v for k, v in constraints.items() if k in _JSON_BOUNDS}


def Q(dimension: Dimension, description: str = "", **constraints: Any) -> Any:  # noqa: N802
    """An annotated SI ``float`` of ``dimension`` for a pydantic field.

    ``constraints`` are pydantic numeric bounds (``gt``, ``ge``, ``lt``, ``le``) in SI.
    """
    text = f"{description} [{dimension.si_unit}]".strip()
    return Annotated[
        float,
        BeforeValidator(lambda v: to_si(v, dimension)),
        WithJsonSchema(
            {
                "anyOf": [
                    {"type": "number", "description": f"in {dimension.si_unit}"}
                    | _json_bounds(constraints),
                    {
                        "type": "string",
                        "description": f"'<number> <unit>' of dimension {dimension.name}",
                        "examples": [f"1 {dimension.si_unit}"],
                        "maxLength": MAX_QUANTITY_CHARS,
                        "pattern": QUANTITY_PATTERN,
                    },
                ],
                "x-unit": dimension.si_unit,
                "description": text,
            }
        ),
        Field(description=text, **constraints),
    ]


def Number(description: str = "", **constraints: Any) -> Any:  # noqa: N802
    """An annotated dimensionless finite ``float`` for a pydantic field."""
    return Annotated[
        float,
        BeforeValidator(_finite_number),
        Field(description=f"{description} [-]".strip(), **constraints),
    ]
