"""Uncertainty studies (CONTRACT §6.3): sampled inputs and percentile bands of the outputs.

A study samples each named input independently (plain Monte Carlo with numpy's PCG64
generator seeded by ``seed``, so the same body gives the same members):

- ``normal``: ``mean``, ``std``;
- ``lognormal``: ``median`` and ``sigma``, the standard deviation of the natural log
  (so ``median * exp(sigma * z)`` with ``z`` standard normal);
- ``uniform``: ``low``, ``high``.

Parameters carry units as anywhere else (``"160 m/s"``); they are converted to the unit
of the location parameter (``mean``, ``median``, ``low``) and each sample is written back
as ``"<number> <that unit>"``, so the scenario schema checks its dimension like any
other value. Plain numbers stay plain numbers (SI).

The bands are the 5, 50 and 95 % points of each output across the members that
succeeded (``numpy.percentile``, linear interpolation between order statistics,
Hyndman & Fan 1996 definition 7).
"""

from __future__ import annotations

import math
import re
from typing import Any

import numpy as np

from app.sweep_spec import SpecError, parse_path
from app.units import registry

PERCENTILES = (5.0, 50.0, 95.0)
PARAMETERS = {
    "normal": ("mean", "std"),
    "lognormal": ("median", "sigma"),
    "uniform": ("low", "high"),
}
#: parameters that are dimensionless whatever the unit of the input
DIMENSIONLESS = {"sigma"}


_NUMBER = re.compile(r"^\s*[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?\s*")


def unit_text(value: str) -> str:
    """The unit part of ``"<number> <unit>"`` as the user wrote it."""
    m = _NUMBER.match(value)
    return value[m.end() :].strip() if m else value.strip()


def _read(value: Any, field: str) -> tuple[float, Any]:
    """A parameter as (magnitude, pint unit or None)."""
    if isinstance(value, bool) or not isinstance(value, int | float | str):
        raise SpecError([(field, "must be a number or a '<number> <unit>' string")])
    if isinstance(value, str):
        if len(value) > 100:
            raise SpecError([(field, "at most 100 characters")])
        try:
            q = registry().Quantity(value.strip())
        except Exception:
            raise SpecError([(field, f"cannot read {value!r} as a quantity")]) from None
        if not hasattr(q, "units"):
            return float(q), None
        magnitude, unit = float(q.magnitude), q.units
    else:
        magnitude, unit = float(value), None
    if not math.isfinite(magnitude):
        raise SpecError([(field, f"must be finite, got {value!r}")])
    return magnitude, unit


def parse_distribution(path: str, spec: Any) -> tuple[str, dict[str, float], str | None]:
    """Check one ``sample`` entry; return (distribution, parameters, unit text or None)."""
    where = f"sample.{path}"
    try:
        parse_path(path)
    except ValueError as exc:
        raise SpecError([(where, str(exc))]) from None
    if not isinstance(spec, dict):
        raise SpecError([(where, "must be an object with a 'distribution'")])
    kind = spec.get("distribution")
    if kind not in PARAMETERS:
        raise SpecError([(f"{where}.distribution", "must be normal, lognormal or uniform")])
    names = PARAMETERS[kind]
    extra = sorted(set(spec) - {"distribution", *names})
    missing = [n for n in names if n not in spec]
    errors = [(f"{where}.{n}", "Extra inputs are not permitted") for n in extra]
    errors += [(f"{where}.{n}", "Field required") for n in missing]
    if errors:
        raise SpecError(errors)
    loc_name = names[0]
    loc, unit = _read(spec[loc_name], f"{where}.{loc_name}")
    params = {loc_name: loc}
    text = unit_text(spec[loc_name]) if unit is not None else None
    for name in names[1:]:
        value, u = _read(spec[name], f"{where}.{name}")
        if name in DIMENSIONLESS:
            if u is not None and not u.dimensionless:
                raise SpecError([(f"{where}.{name}", "is dimensionless (the std of ln x)")])
        elif (u is None) != (unit is None):
            raise SpecError(
                [(f"{where}.{name}", f"give {loc_name} and {name} both with units or neither")]
            )
        elif u is not None:
            try:
                value = float(registry().Quantity(value, u).to(unit).magnitude)
            except Exception:
                raise SpecError(
                    [(f"{where}.{name}", f"has units {u} that do not convert to {unit}")]
                ) from None
        params[name] = value
    if kind == "normal" and not params["std"] >= 0:
        raise SpecError([(f"{where}.std", "must be >= 0")])
    if kind == "lognormal":
        if not params["median"] > 0:
            raise SpecError([(f"{where}.median", "must be > 0")])
        if not params["sigma"] >= 0:
            raise SpecError([(f"{where}.sigma", "must be >= 0")])
    if kind == "uniform" and not params["high"] >= params["low"]:
        raise SpecError([(f"{where}.high", "must be >= low")])
    return kind, params, text


def draw(kind: str, params: dict[str, float], count: int, rng: np.random.Generator) -> np.ndarray:
    """``count`` samples of one distribution."""
    if kind == "normal":
        return rng.normal(params["mean"], params["std"], count)
    if kind == "lognormal":
        return rng.lognormal(math.log(params["median"]), params["sigma"], count)
    return rng.uniform(params["low"], params["high"], count)


def sample_values(sample: dict[str, Any], count: int, seed: int) -> list[dict[str, Any]]:
    """Per member, ``{path: value}`` with the value as a number or ``"<x> <unit>"``."""
    if not isinstance(sample, dict) or not sample:
        raise SpecError([("sample", "give at least one path with a distribution")])
    parsed = {}
    errors: list[tuple[str, str]] = []
    for path, spec in sample.items():
        try:
            parsed[path] = parse_distribution(path, spec)
        except SpecError as exc:
            errors += exc.errors
    if errors:
        raise SpecError(errors)
    rng = np.random.default_rng(seed)
    columns = {}
    for path, (kind, params, unit) in parsed.items():
        x = draw(kind, params, count, rng)
        columns[path] = [float(v) if unit is None else f"{float(v)!r} {unit}" for v in x]
    return [{p: columns[p][i] for p in parsed} for i in range(count)]


def bands(stack: np.ndarray) -> dict[str, list[float]]:
    """5/50/95 % points over the first axis (members) of ``stack``."""
    p = np.percentile(stack, PERCENTILES, axis=0)
    return {f"p{int(q)}": p[i].tolist() for i, q in enumerate(PERCENTILES)}
