"""Measured roughness profile files, read by the command line (app.profile_schema).

``inline_profile_files(doc, base)`` replaces every ``{"type": "measured_profile",
"file": ...}`` roughness component of a scenario document by the profile inline, the
path taken relative to ``base`` (the scenario file's folder). A file that cannot be
used is a :class:`app.schema.ScenarioError` naming the field and the file's line.
Imported by ``railvib submit``, which has no need of the schema: its limits are read
where a file is parsed.
"""

from __future__ import annotations

import copy
import csv
import io
import math
from pathlib import Path
from typing import Any

#: largest profile file read [bytes]
MAX_FILE_BYTES = 64 * 1024 * 1024


class ProfileFileError(ValueError):
    """A profile file that cannot be read: ``line`` is its 1-based line number (0: whole)."""

    def __init__(self, line: int, message: str):
        self.line = line
        super().__init__(f"line {line}: {message}" if line else message)


def _number(text: str, line: int, column: int) -> float:
    try:
        value = float(text)
    except ValueError:
        raise ProfileFileError(line, f"column {column}: {text.strip()!r} is not a number") from None
    if not math.isfinite(value):
        raise ProfileFileError(line, f"column {column}: {text.strip()!r} is not a finite number")
    return value


def parse_profile_csv(text: str) -> dict[str, Any]:
    """``lateral_position``, ``position`` and ``heights`` [m] of a profile CSV (see module).

    Rows are checked as read: finite numbers, one height per line, increasing positions.
    """
    from app.profile_schema import MAX_LINES, MAX_PROFILE_POINTS

    rows = [
        (n, r) for n, r in enumerate(csv.reader(io.StringIO(text)), 1) if any(c.strip() for c in r)
    ]
    if not rows:
        raise ProfileFileError(0, "the file is empty")
    head_line, head = rows[0]
    if len(head) < 2:
        raise ProfileFileError(
            head_line, "the header needs a label then the lines' lateral positions"
        )
    lateral = [_number(c, head_line, k + 2) for k, c in enumerate(head[1:])]
    if len(lateral) > MAX_LINES:
        raise ProfileFileError(head_line, f"{len(lateral)} lines; at most {MAX_LINES}")
    for k in range(1, len(lateral)):
        if lateral[k] <= lateral[k - 1]:
            raise ProfileFileError(
                head_line, f"column {k + 2}: lateral positions must increase across the header"
            )
    if len(rows) - 1 > MAX_PROFILE_POINTS:
        raise ProfileFileError(0, f"{len(rows) - 1} positions; at most {MAX_PROFILE_POINTS}")
    position: list[float] = []
    heights: list[list[float]] = [[] for _ in lateral]
    for line, row in rows[1:]:
        if len(row) != len(lateral) + 1:
            raise ProfileFileError(line, f"{len(row)} columns; the header has {len(lateral) + 1}")
        x = _number(row[0], line, 1)
        if position and x <= position[-1]:
            raise ProfileFileError(
                line,
                f"position {x:.6g} m does not exceed the previous one "
                f"({position[-1]:.6g} m): positions must increase",
            )
        position.append(x)
        for k, c in enumerate(row[1:]):
            heights[k].append(_number(c, line, k + 2))
    if len(position) < 2:
        raise ProfileFileError(0, "a profile needs at least 2 positions")
    return {"lateral_position": lateral, "position": position, "heights": heights}


def inline_profile_files(doc: Any, base: Path) -> Any:
    """``doc`` with its profile files read and inlined (a copy if anything changed)."""
    from app.scenario_json import ScenarioError

    try:
        comps = doc["excitation"]["roughness"]
    except (KeyError, TypeError):
        return doc
    if not isinstance(comps, list):
        return doc
    out = None
    for i, c in enumerate(comps):
        if not (isinstance(c, dict) and c.get("type") == "measured_profile" and "file" in c):
            continue
        field = f"excitation.roughness[{i}].file"
        name = c["file"]
        if not isinstance(name, str) or not name:
            raise ScenarioError([(field, "a file name (string) is expected")])
        path = base / name
        try:
            if path.stat().st_size > MAX_FILE_BYTES:
                raise ScenarioError([(field, f"{name}: larger than {MAX_FILE_BYTES} bytes")])
            parsed = parse_profile_csv(path.read_text(encoding="utf-8"))
        except FileNotFoundError:
            raise ScenarioError([(field, f"{name}: no such file")]) from None
        except (OSError, UnicodeDecodeError) as exc:
            raise ScenarioError([(field, f"{name}: cannot read: {exc}")]) from None
        except ProfileFileError as exc:
            raise ScenarioError([(field, f"{name}: {exc}")]) from None
        if out is None:
            out = copy.deepcopy(doc)
        inline = {k: v for k, v in c.items() if k != "file"}
        inline.update(parsed)
        out["excitation"]["roughness"][i] = inline
    return doc if out is None else out
