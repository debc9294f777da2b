"""A scenario document as JSON, before its schema: parsing and the error type.

Light on purpose (the standard library only): ``railvib submit`` and ``railvib batch``
read and check a document's JSON and send it; the server validates it. Importing the
schema (:mod:`app.schema`: pydantic, the solver's scenario types, numpy) cost each of
those commands ~0.3-0.4 s of CPU for two names.
"""

from __future__ import annotations

import json
from typing import Any


class ScenarioError(ValueError):
    """A scenario document that does not validate; ``errors`` are (path, message) pairs."""

    def __init__(self, errors: list[tuple[str, str]]):
        self.errors = errors
        super().__init__("; ".join(f"{p}: {m}" for p, m in errors))


def _reject_constants(token: str) -> Any:
    raise ValueError(f"{token} is not a number")


def parse_json(text: str | bytes) -> Any:
    """JSON without the NaN/Infinity extensions (they are not JSON)."""
    return json.loads(text, parse_constant=_reject_constants)
