"""Compare two ``railvib run`` result JSON files: every array of every series (and of
their attributes) and every summary number, element by element.

Prints how many entries differ, the largest element-wise relative difference
(``|a - b| / max(|a|, |b|)``), the largest difference relative to each array's largest
magnitude, any non-numeric difference, and the worst entries. Exit status 1 if any
relative difference exceeds ``--tolerance`` (default 1e-9) or anything non-numeric
differs.

    .venv/bin/python benchmarks/compare_results.py main.json mine.json [--tolerance 1e-9]
"""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

import numpy as np


def _numeric_array(a: list) -> np.ndarray | None:
    try:
        x = np.asarray(a, dtype=float)
    except (TypeError, ValueError):
        return None
    return x if x.ndim >= 1 else None


def walk(a: Any, b: Any, path: str, out: list) -> None:
    """Append ``(path, kind, detail)`` for each difference between ``a`` and ``b``."""
    if isinstance(a, dict) and isinstance(b, dict):
        if set(a) != set(b):
            out.append((path, "keys", sorted(map(str, set(a) ^ set(b)))))
            return
        for k in a:
            walk(a[k], b[k], f"{path}.{k}", out)
    elif isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            out.append((path, "length", (len(a), len(b))))
            return
        x, y = _numeric_array(a), _numeric_array(b)
        if x is not None and y is not None and x.shape == y.shape:
            if not np.array_equal(x, y, equal_nan=True):
                d = np.abs(x - y)
                scale = np.maximum(np.abs(x), np.abs(y))
                with np.errstate(divide="ignore", invalid="ignore"):
                    rel = np.where(d == 0, 0.0, d / scale)
                top = max(float(np.nanmax(np.abs(x))), 1e-300)
                out.append((path, "array", (float(np.nanmax(rel)), float(np.nanmax(d)) / top)))
            return
        for i, (u, v) in enumerate(zip(a, b, strict=True)):
            walk(u, v, f"{path}[{i}]", out)
    elif (
        isinstance(a, bool)
        or isinstance(b, bool)
        or not (isinstance(a, int | float) and isinstance(b, int | float))
    ):
        if a != b:
            out.append((path, "value", (str(a)[:80], str(b)[:80])))
    elif a != b:
        rel = abs(a - b) / max(abs(a), abs(b))
        out.append((path, "number", (rel, rel)))


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("first")
    parser.add_argument("second")
    parser.add_argument("--tolerance", type=float, default=1e-9)
    args = parser.parse_args()
    with open(args.first) as fa, open(args.second) as fb:
        a, b = json.load(fa), json.load(fb)
    out: list = []
    walk(a, b, "", out)
    numeric = [o for o in out if o[1] in ("array", "number")]
    worst = max((o[2][0] for o in numeric), default=0.0)
    worst_of_max = max((o[2][1] for o in numeric), default=0.0)
    other = len(out) - len(numeric)
    print(
        f"{len(out)} differing entries; largest element-wise relative {worst:.2e}, largest "
        f"relative to the array's largest {worst_of_max:.2e}; non-numeric {other}"
    )
    for o in sorted(out, key=lambda o: -o[2][0] if o in numeric else 1.0)[:8]:
        print("  ", o)
    return 1 if worst > args.tolerance or other else 0


if __name__ == "__main__":
    sys.exit(main())
