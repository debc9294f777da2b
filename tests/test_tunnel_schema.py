"""Tunnel scenarios (CONTRACT §6.1): the shared example validates; bad input names its field."""

from __future__ import annotations

import copy
import json
from pathlib import Path

import pytest

from app.schema import ScenarioError, validate
from tests.conftest import SHARED

METRO = SHARED / "scenarios-next" / "metro_tunnel_resilient_wheel.json"
DATA = Path(__file__).parent / "data" / "tunnel"


def _metro() -> dict:
    path = METRO
    if not path.exists():
        pytest.skip("shared scenarios-next not available")
    return json.loads(path.read_text())


def test_shared_metro_tunnel_validates():
    si = validate(_metro()).to_si()
    assert si["track"]["foundation"] == "tunnel"
    assert si["track"]["tunnel"]["axis_depth"] == 20.0
    wall = next(r for r in si["receivers"] if r["name"] == "wall")
    assert wall["tunnel_wall_angle"] == pytest.approx(3.141592653589793 / 2)


@pytest.mark.parametrize("path", sorted(DATA.glob("*.json")), ids=lambda p: p.stem)
def test_tunnel_variants_validate(path):
    assert validate(json.loads(path.read_text())).to_si()["track"]["foundation"] == "tunnel"


def _errors(doc) -> list[tuple[str, str]]:
    with pytest.raises(ScenarioError) as exc:
        validate(doc)
    return exc.value.errors


@pytest.mark.parametrize(
    ("change", "field", "words"),
    [
        (
            lambda d: d["track"]["tunnel"].update(axis_depth="2.9 m"),
            "track.tunnel.axis_depth",
            "shallower than the tunnel's outer radius",
        ),
        (
            lambda d: d["track"]["tunnel"].update(lining_thickness="3 m"),
            "track.tunnel.lining_thickness",
            "smaller than inner_radius",
        ),
        (lambda d: d["track"].update(model="ballasted"), "track.foundation", "slab_beam"),
        (
            lambda d: d["track"]["tunnel"].update(youngs_modulus="36 GPa/m"),
            "track.tunnel.youngs_modulus",
            "dimension",
        ),
        (
            lambda d: d["track"]["tunnel"].update(inner_radius=float("nan")),
            "track.tunnel.inner_radius",
            "finite",
        ),
        (
            lambda d: d["receivers"][0].update(tunnel_wall_angle="90 m"),
            "receivers[0].tunnel_wall_angle",
            "dimension",
        ),
    ],
)
def test_bad_tunnel_input_names_the_field(change, field, words):
    doc = copy.deepcopy(_metro())
    change(doc)
    errors = _errors(doc)
    assert any(path.startswith(field) and words in msg for path, msg in errors), errors


def test_wall_receiver_without_tunnel_is_an_error():
    doc = copy.deepcopy(_metro())
    doc["track"]["foundation"] = "rigid"
    del doc["track"]["tunnel"]
    errors = _errors(doc)
    assert any("tunnel_wall_angle" in msg or "tunnel wall" in msg for _, msg in errors), errors


def test_tunnel_crown_in_the_layers_is_an_error():
    doc = copy.deepcopy(_metro())
    doc["track"]["tunnel"]["axis_depth"] = "15 m"
    errors = _errors(doc)
    # a document-level check that names its field is reported at that field (issue 11)
    assert ("track.tunnel.axis_depth", errors[0][1]) in errors and "crown" in errors[0][1], errors
