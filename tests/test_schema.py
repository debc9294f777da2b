"""The scenario schema (CONTRACT §2): every shared scenario validates; bad input is an
error naming the field; units are parsed and dimension-checked."""

from __future__ import annotations

import copy
import json
import math

import pytest

from app.schema import Scenario, ScenarioError, parse_json, validate
from app.units import STIFFNESS_PER_LENGTH, QuantityError, to_si
from tests.conftest import load_raw, scenario_paths


@pytest.mark.parametrize("path", scenario_paths(), ids=lambda p: p.stem)
def test_every_shared_scenario_validates(path):
    doc = json.loads(path.read_text())
    si = validate(doc).to_si()
    assert si["name"] == doc["name"]
    # the SI dict validates again to itself (numbers are SI)
    assert validate(si).to_si() == si


def test_shared_scenarios_exist():
    assert len(scenario_paths()) >= 6


@pytest.mark.parametrize(
    ("text", "si"),
    [
        ("50 km/h", 50 / 3.6),
        ("102 MN/m^2", 102e6),
        ("6.4 kN*s/m", 6400.0),
        ("3055 cm^4", 3055e-8),
        ("20 um", 20e-6),
        ("1.04e11 N/m^1.5", 1.04e11),
        ("2 mm", 2e-3),
    ],
)
def test_unit_strings_convert_to_si(text, si):
    """Conversions checked against hand arithmetic (exact to rounding)."""
    dims = {
        "km/h": "SPEED", "MN/m^2": "STIFFNESS_PER_LENGTH", "kN*s/m": "DAMPING",
        "cm^4": "SECOND_MOMENT", "um": "LENGTH", "N/m^1.5": "HERTZ_CONSTANT", "mm": "LENGTH",
    }  # fmt: skip
    import app.units as u

    dim = getattr(u, dims[text.split(" ", 1)[1]])
    assert to_si(text, dim) == pytest.approx(si, rel=1e-12)


def test_units_read_before_need_no_pint(tmp_path):
    # issue 11 (start-up): the factors pint gave are kept on disk, so validating a
    # scenario whose units were all read before does not import pint; the SI values are
    # the same to the bit, and a wrong dimension is still caught (by pint) and named
    import os
    import subprocess
    import sys

    from tests.conftest import ROOT, SCENARIOS

    code = (
        "import json, sys\n"
        "from app.schema import load_scenario\n"
        "from app.units import LENGTH, QuantityError, to_si\n"
        f"doc = load_scenario({str(SCENARIOS / 'ballasted_flat_300kmh.json')!r})\n"
        "pint = 'pint' in sys.modules\n"
        "try:\n"
        "    to_si('3 kg', LENGTH)\n"
        "    wrong = ''\n"
        "except QuantityError as exc:\n"
        "    wrong = str(exc)\n"
        "print(json.dumps([pint, doc, wrong]))\n"
    )
    env = {**os.environ, "RAILVIB_UNITS_CACHE": str(tmp_path), "PYTHONPATH": str(ROOT)}

    def run():
        out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                             env=env, cwd=ROOT, check=True)  # fmt: skip
        return json.loads(out.stdout)

    first, second = run(), run()
    assert first[0] is True and second[0] is False  # pint only the first time
    assert second[1] == first[1]  # the same SI numbers (JSON round trip: exact)
    assert first[1]["speed"] == pytest.approx(300 / 3.6, rel=1e-15)
    assert first[1]["track"]["pad"]["stiffness"] == pytest.approx(1e8, rel=1e-15)
    assert "[mass]" in second[2] and "[length]" in second[2]
    assert list(tmp_path.glob("units-*.json"))
    # an unreadable table is no table: pint again, same numbers
    for table in tmp_path.glob("units-*.json"):
        table.write_text("{not json")
    third = run()
    assert third[0] is True and third[1] == first[1]


def test_wrong_dimension_names_both_dimensions():
    with pytest.raises(QuantityError) as err:
        to_si("100 kN/mm", STIFFNESS_PER_LENGTH)
    msg = str(err.value)
    assert "[mass] / [time] ** 2" in msg and "[mass] / [length] / [time] ** 2" in msg


def _errors(doc) -> dict[str, str]:
    with pytest.raises(ScenarioError) as err:
        validate(doc)
    return dict(err.value.errors)


def _base():
    return load_raw("ballasted_two_layer_continuous")


def test_wrong_unit_in_scenario_names_field():
    doc = _base()
    doc["track"]["pad"]["stiffness"] = "350 MN/m^2"
    errs = _errors(doc)
    assert "track.pad.stiffness" in errs
    assert "stiffness" in errs["track.pad.stiffness"]


@pytest.mark.parametrize(
    ("path", "value"),
    [
        (("vehicle", "wheelset_mass"), -1),
        (("vehicle", "wheelset_mass"), 0),
        (("vehicle", "wheelset_mass"), math.nan),
        (("vehicle", "wheelset_mass"), math.inf),
        (("vehicle", "wheelset_mass"), "nan kg"),
        (("vehicle", "static_load"), "-75 kN"),
        (("track", "pad", "stiffness"), -1.0),
        (("track", "pad", "loss_factor"), 10.0),
        (("track", "pad", "loss_factor"), -0.1),
        (("track", "ballast", "loss_factor"), math.nan),
        (("speed"), "1e400 m/s"),
        (("speed"), "5 kg"),
        (("track", "rail", "second_moment"), "abc"),
        (("track", "sleeper", "mass"), True),
    ],
)
def test_bad_values_are_errors_naming_the_field(path, value):
    doc = _base()
    path = (path,) if isinstance(path, str) else path
    node = doc
    for key in path[:-1]:
        node = node[key]
    node[path[-1]] = value
    errs = _errors(doc)
    assert ".".join(path) in errs, errs


def test_unknown_and_misspelt_keys_are_errors():
    doc = _base()
    doc["vehicle"]["wheelset_mas"] = "600 kg"
    doc["extra"] = 1
    errs = _errors(doc)
    assert "vehicle.wheelset_mas" in errs and "extra" in errs


def test_rail_outside_slab_is_an_error():
    doc = load_raw("tram_slab_soft_ground")
    doc["track"]["slab"]["rail_lateral_position"] = "3.4 m"  # half width is 3.3 m
    errs = _errors(doc)
    assert any("outside the slab" in m for m in errs.values())


def test_absurd_sizes_are_errors():
    doc = _base()
    doc["analysis"]["frequency"] = {"min": 0, "max": "3000 Hz", "step": "0.001 Hz"}
    assert any("at most" in m for m in _errors(doc).values())
    doc = _base()
    doc["analysis"]["time_domain"]["track_length"] = "10 km"  # 360 s at 50 kHz
    assert any("time steps" in m for m in _errors(doc).values())
    doc = _base()
    doc["analysis"]["time_domain"]["sample_rate"] = "10 MHz"  # measured: 19 GB of kernels
    assert "analysis.time_domain.sample_rate" in _errors(doc)


def test_every_bad_field_is_reported_at_once():
    doc = _base()
    doc["vehicle"]["wheelset_mass"] = -1
    doc["track"]["pad"]["loss_factor"] = 11
    doc["speed"] = "fast"
    errs = _errors(doc)
    assert {"vehicle.wheelset_mass", "track.pad.loss_factor", "speed"} <= set(errs)


def test_model_specific_requirements():
    doc = _base()
    del doc["track"]["ballast"]
    assert any("ballast" in m for m in _errors(doc).values())
    doc = load_raw("metro_slab_steel_wheel")
    doc["vehicle"]["static_load"] = "70 kN"
    assert any("static_load" in m for m in _errors(doc).values())
    doc = load_raw("metro_slab_resilient_wheel")
    doc["vehicle"]["resilient_wheel"]["rim_mass"] = "800 kg"
    assert any("rim_mass" in m for m in _errors(doc).values())


def test_nan_is_not_json():
    with pytest.raises(ValueError):
        parse_json('{"speed": NaN}')
    with pytest.raises(ValueError):
        parse_json('{"speed": Infinity}')


def test_roughness_components_validate():
    doc = _base()
    doc["excitation"]["roughness"] = [
        {"type": "fra_class", "class": 7},
        {"type": "third_octave_spectrum", "wavelength": [1.0, 0.5], "level_dB_re_1um": [3]},
        {"type": "sinusoid", "wavelength": "50 mm", "amplitude": "1 s"},
    ]
    errs = _errors(doc)
    assert "excitation.roughness[0].class" in errs
    assert "excitation.roughness[1]" in errs
    assert "excitation.roughness[2].amplitude" in errs


def test_json_schema_states_units():
    schema = json.dumps(Scenario.model_json_schema(by_alias=True))
    assert "N/m^2" in schema and "x-unit" in schema


def test_to_si_is_plain_numbers():
    si = validate(load_raw("tram_slab_soft_ground")).to_si()
    assert si["speed"] == pytest.approx(50 / 3.6)
    assert si["track"]["pad"]["stiffness_per_length"] == pytest.approx(102e6)
    assert si["excitation"]["roughness"][0]["wavelength"][0] == 4.0
    copy.deepcopy(si)
    json.dumps(si, allow_nan=False)


def test_slab_beam_by_its_section():
    """EI = E b h^3/12 and m = rho b h of a rectangular slab beam (hand arithmetic)."""

    doc = load_raw("metro_slab_steel_wheel")
    doc["track"]["slab"] = {"youngs_modulus": "30 GPa", "width": "1.2 m",
                            "thickness": "0.3 m", "density": "2400 kg/m^3",
                            "loss_factor": 0.02}  # fmt: skip
    slab = validate(doc).to_solver().track.slab_beam
    assert slab.bending_stiffness == pytest.approx(30e9 * 1.2 * 0.3**3 / 12, rel=1e-12)
    assert slab.mass_per_length == pytest.approx(2400 * 1.2 * 0.3, rel=1e-12)
    del doc["track"]["slab"]["density"]
    assert any("section" in m for m in _errors(doc).values())
