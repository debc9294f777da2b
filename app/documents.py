"""The result document of CONTRACT §3, and series as JSON, CSV and NPY.

A series travels as ``(meta, values, axes)``: ``meta`` the JSON-safe description
(name, kind, quantity, unit, reference, attrs, axis names and units), ``values`` the data
array (real or complex) and ``axes`` the axis value arrays. The same triple is stored in
the database (``app.storage``) and rendered here.
"""

from __future__ import annotations

import csv
import io
import math
from typing import Any

import numpy as np

from solver import __version__
from solver.errors import SolverError
from solver.result import Result, Series


def _json_safe(value: Any) -> Any:
    if isinstance(value, dict):
        return {str(k): _json_safe(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_json_safe(v) for v in value]
    if isinstance(value, np.ndarray):
        return _json_safe(value.tolist())
    if isinstance(value, np.bool_ | bool):
        return bool(value)
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, np.floating | float):
        v = float(value)
        return v if math.isfinite(v) else None
    if isinstance(value, np.complexfloating | complex):
        return {"real": _json_safe(value.real), "imag": _json_safe(value.imag)}
    return value


def series_parts(series: Series) -> tuple[dict[str, Any], np.ndarray, list[np.ndarray]]:
    """Split a solver series into its JSON metadata, values and axis arrays."""
    values = np.asarray(series.values)
    for name, arr in [("values", values), *[(a.name, a.values) for a in series.axes]]:
        if not np.all(np.isfinite(arr)):
            raise SolverError(f"series {series.name}: {name} has non-finite entries")
    meta = {
        "name": series.name,
        "kind": series.kind,
        "quantity": series.quantity,
        "unit": series.unit,
        "reference": series.reference,
        "attrs": _json_safe(series.attrs),
        "axes": [{"name": a.name, "unit": a.unit} for a in series.axes],
        "complex": bool(np.iscomplexobj(values)),
        "shape": list(values.shape),
    }
    return meta, values, [np.asarray(a.values, dtype=float) for a in series.axes]


def _json_array(values: np.ndarray, arrays: bool) -> Any:
    """``values`` as nested lists, or (``arrays``) as itself when it is a C-contiguous
    float64 array: orjson writes those (``OPT_SERIALIZE_NUMPY``) with the same text as
    the lists, 2-3 times faster and without the lists (:func:`app.cli.result_json`)."""
    if arrays and values.dtype == np.float64 and values.flags.c_contiguous:
        return values
    return values.tolist()


def series_json(
    meta: dict[str, Any], values: np.ndarray, axes: list[np.ndarray], arrays: bool = False
) -> dict:
    """One series in the form of CONTRACT §3 (``arrays``: float64 arrays left as numpy
    arrays, for :func:`app.cli.result_json`; else lists)."""
    doc: dict[str, Any] = {
        "name": meta["name"],
        "kind": meta["kind"],
        "quantity": meta["quantity"],
        "unit": meta["unit"],
    }
    axis_docs = [
        {"name": a["name"], "unit": a["unit"], "values": _json_array(v, arrays)}
        for a, v in zip(meta["axes"], axes, strict=True)
    ]
    if len(axis_docs) == 1:
        doc["axis"] = axis_docs[0]
    else:
        doc["axes"] = axis_docs
    if meta.get("complex"):
        doc["real"] = values.real.tolist()
        doc["imag"] = values.imag.tolist()
    else:
        doc["values"] = _json_array(values, arrays)
    if meta.get("reference") is not None:
        doc["reference"] = meta["reference"]
    if meta.get("attrs"):
        doc["attrs"] = meta["attrs"]
    return doc


def series_csv(meta: dict[str, Any], values: np.ndarray, axes: list[np.ndarray]) -> str:
    """One series as CSV: a column per axis, then ``value`` or ``real`` and ``imag``.

    Several axes are written in long form, one row per combination in axis order.
    """
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    head = [f"{a['name']} [{a['unit']}]" for a in meta["axes"]]
    unit = meta["unit"]
    if meta.get("complex"):
        head += [f"real [{unit}]", f"imag [{unit}]"]
    else:
        head += [f"value [{unit}]"]
    writer.writerow(head)
    grids = np.meshgrid(*axes, indexing="ij")
    flat_axes = [g.ravel() for g in grids]
    flat = values.ravel()
    for i in range(flat.size):
        row = [repr(float(g[i])) for g in flat_axes]
        if meta.get("complex"):
            row += [repr(float(flat[i].real)), repr(float(flat[i].imag))]
        else:
            row += [repr(float(flat[i]))]
        writer.writerow(row)
    return out.getvalue()


def series_npy(values: np.ndarray) -> bytes:
    """The values array as ``.npy`` bytes (complex stays complex)."""
    buf = io.BytesIO()
    np.save(buf, values, allow_pickle=False)
    return buf.getvalue()


def result_document(
    scenario_si: dict[str, Any],
    summary: dict[str, Any],
    series: list[tuple[dict[str, Any], np.ndarray, list[np.ndarray]]],
    solver_version: str | None = None,
    warnings: list[str] | None = None,
    arrays: bool = False,
) -> dict[str, Any]:
    """The whole result document of CONTRACT §3 (``warnings``: CONTRACT §6.1;
    ``arrays``: as :func:`series_json`)."""
    return {
        "schema_version": 1,
        "solver_version": solver_version or __version__,
        "scenario": scenario_si,
        "summary": _json_safe(summary),
        "warnings": list(warnings or []),
        "series": [series_json(*s, arrays=arrays) for s in series],
    }


def document_from_result(
    scenario_si: dict[str, Any], result: Result, arrays: bool = False
) -> dict[str, Any]:
    """The result document for an in-process run (``arrays``: as :func:`series_json`)."""
    return result_document(
        scenario_si,
        result.summary,
        [series_parts(s) for s in result.series],
        warnings=result.warnings,
        arrays=arrays,
    )
