"""The scenario's ``assessment`` section: validation, SI conversion, and the solver's use."""

from __future__ import annotations

import json

import pytest
from pydantic import ValidationError

from app.assessment_schema import Assessment
from tests.conftest import SCENARIOS

SCENARIO = SCENARIOS / "tram_slab_soft_ground.json"


def _criteria():
    return [
        {"standard": "fta_2018", "land_use_category": 2, "event_frequency": "frequent"},
        {
            "standard": "din_4150_2",
            "building_category": "residential",
            "period": "night",
            "exposure_duration": "4 min",
        },
    ]


def test_valid_assessment_dumps_si():
    """A unit string for the exposure becomes seconds (4 min = 240 s); the DIN source
    defaults to the railway rules of DIN 4150-2 6.5.3."""
    doc = Assessment.model_validate({"criteria": _criteria(), "receivers": ["ground_8m"]})
    dumped = doc.model_dump()
    assert dumped["criteria"][1]["exposure_duration"] == 240.0
    assert dumped["criteria"][1]["source"] == "railway"
    assert dumped["criteria"][0]["land_use_category"] == 2


@pytest.mark.parametrize(
    ("change", "where"),
    [
        ({"land_use_category": 4}, "land_use_category"),
        ({"event_frequency": "daily"}, "event_frequency"),
        ({"colour": "red"}, "colour"),
        ({"standard": "iso_9999"}, "standard"),
    ],
)
def test_bad_fta_criterion_names_the_field(change, where):
    crit = {**_criteria()[0], **change}
    with pytest.raises(ValidationError) as info:
        Assessment.model_validate({"criteria": [crit]})
    assert where in str(info.value) or "tag" in str(info.value)


def test_gb_10070_criterion():
    """GB 10070-88 zones and periods validate; an unknown zone is named in the error."""
    crit = {"standard": "gb_10070", "zone": "trunk_railway", "period": "night"}
    assert Assessment.model_validate({"criteria": [crit]}).model_dump()["criteria"][0] == crit
    with pytest.raises(ValidationError, match="zone"):
        Assessment.model_validate({"criteria": [{**crit, "zone": "harbour"}]})


def test_rest_exposure_rules():
    """Rest hours exist by day only, and need the exposure outside them too."""
    day = {**_criteria()[1], "period": "day", "rest_exposure_duration": "30 min"}
    assert Assessment.model_validate({"criteria": [day]}).criteria[0].rest_exposure_duration == 1800
    with pytest.raises(ValidationError, match="day period only"):
        Assessment.model_validate({"criteria": [{**day, "period": "night"}]})
    no_exposure = {k: v for k, v in day.items() if k != "exposure_duration"}
    with pytest.raises(ValidationError, match="needs exposure_duration"):
        Assessment.model_validate({"criteria": [no_exposure]})
    night = {**_criteria()[1], "exposure_duration": "9 h"}
    with pytest.raises(ValidationError, match="longer than the night period"):
        Assessment.model_validate({"criteria": [night]})


def test_exposure_with_wrong_dimension_is_rejected():
    crit = {**_criteria()[1], "exposure_duration": "4 m"}
    with pytest.raises(ValidationError, match="time"):
        Assessment.model_validate({"criteria": [crit]})


def test_empty_criteria_and_unknown_keys_are_rejected():
    with pytest.raises(ValidationError):
        Assessment.model_validate({"criteria": []})
    with pytest.raises(ValidationError):
        Assessment.model_validate({"criteria": _criteria(), "reciever": ["x"]})


def test_scenario_with_assessment_reaches_the_solver():
    """Through the public schema (if the lead has plugged the model in): the scenario's
    assessment arrives in solver.scenario.Scenario.assessment as SI numbers."""
    from app import schema

    if "assessment" not in schema.Scenario.model_fields:
        pytest.skip("app.schema.Scenario has no assessment field yet")
    with open(SCENARIO) as fh:
        doc = json.load(fh)
    doc["assessment"] = {"criteria": _criteria()}
    scenario = schema.validate(doc).to_solver()
    assert scenario.assessment["criteria"][1]["exposure_duration"] == 240.0
    assert scenario.assessment["criteria"][0]["standard"] == "fta_2018"
