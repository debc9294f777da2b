"""``analysis.damping`` (issue 11, one model in both domains): the schema option and the
shared scenarios' frequency-domain results under the causal model (solver.damping)."""

from __future__ import annotations

import copy

import numpy as np
import pytest

from app.schema import ScenarioError, validate
from solver.damping import DEFAULT_BAND, HYSTERETIC, DampingModel
from tests.conftest import SHARED, load_raw


def _errors(doc) -> dict[str, str]:
    with pytest.raises(ScenarioError) as err:
        validate(doc)
    return dict(err.value.errors)


def _with_damping(name: str, damping) -> dict:
    doc = copy.deepcopy(load_raw(name))
    doc["analysis"]["damping"] = damping
    return doc


def test_absent_damping_is_hysteretic_and_not_echoed():
    """No ``analysis.damping``: every element keeps the hysteretic model, and the stored SI
    scenario (CONTRACT §3 ``scenario``) has no new key."""
    v = validate(load_raw("tram_slab_soft_ground"))
    assert "damping" not in v.to_si()["analysis"]
    s = v.to_solver()
    assert s.analysis.damping == HYSTERETIC
    assert s.track.pad.damping_model == HYSTERETIC
    assert s.ground.halfspace.damping_model == HYSTERETIC


def test_causal_damping_parses_units_and_reaches_every_element():
    """Units parsed with pint at the schema boundary; the model is set on the rail, pads,
    slab and every ground medium; the SI echo validates to itself."""
    doc = _with_damping(
        "tram_slab_soft_ground",
        {"model": "causal", "reference_frequency": "0.05 kHz", "band": ["2 Hz", "5 kHz"]},
    )
    v = validate(doc)
    expect = DampingModel("causal", 50.0, (2.0, 5000.0))
    s = v.to_solver()
    assert s.analysis.damping == expect
    for element in (s.track.rail, s.track.pad, s.track.slab_plate, s.ground.halfspace):
        assert element.damping_model == expect
    assert all(m.damping_model == expect for m in s.ground.layers)
    assert validate(v.to_si()).to_solver().analysis.damping == expect
    default = validate(_with_damping("metro_slab_steel_wheel", {"model": "causal"})).to_solver()
    assert default.analysis.damping == DampingModel("causal", 100.0, DEFAULT_BAND)


@pytest.mark.parametrize(
    ("damping", "field"),
    [
        ({"model": "viscous"}, "analysis.damping.model"),
        (
            {"model": "causal", "reference_frequency": "5 kg"},
            "analysis.damping.reference_frequency",
        ),
        ({"model": "causal", "reference_frequency": -3}, "analysis.damping.reference_frequency"),
        ({"model": "causal", "band": ["5 kHz", "2 Hz"]}, "analysis.damping.band"),
        ({"model": "causal", "band": ["2 Hz"]}, "analysis.damping.band"),
        ({"model": "causal", "band": ["2 Hz", "3 m"]}, "analysis.damping.band[1]"),
        ({"model": "causal", "band": [1e-3, 1e5]}, "analysis.damping.band"),
        ({"model": "causal", "q": 3}, "analysis.damping.q"),
    ],
)
def test_bad_damping_values_are_errors_naming_the_field(damping, field):
    """Bad ``analysis.damping`` values are validation errors (422 / exit 2) naming the field."""
    errs = _errors(_with_damping("ballasted_two_layer_continuous", damping))
    assert field in errs, errs


def test_causal_damping_is_refused_where_moduli_are_assembled_once():
    """The tunnel's lining and soil (and a continuum substructure) stay hysteretic in this
    version: asking for causal damping there is an error naming analysis.damping.model,
    not a silent mix of models."""
    import json

    doc = json.loads((SHARED / "scenarios-next/metro_tunnel_resilient_wheel.json").read_text())
    doc["analysis"]["damping"] = {"model": "causal"}
    errs = _errors(doc)
    assert "tunnel" in errs.get("analysis.damping.model", ""), errs


# ---------------------------------------------------------------------------------------
# The shared scenarios' frequency domain under causal damping


def _scaled(node, scale: float):
    """Every ``*loss_factor`` of a document multiplied by ``scale``."""
    if isinstance(node, dict):
        return {
            k: v * scale if "loss_factor" in k and isinstance(v, int | float) else _scaled(v, scale)
            for k, v in node.items()
        }
    if isinstance(node, list):
        return [_scaled(v, scale) for v in node]
    return node


def _fd_levels(doc: dict, causal: bool, step: str) -> tuple[dict[str, np.ndarray], dict]:
    """20 log10 |series| (band levels as they are) of the frequency-domain results compared:
    contact force third octaves, track receptances, slab and receiver series."""
    from solver import chain

    doc = copy.deepcopy(doc)
    doc["analysis"].setdefault("time_domain", {})["enabled"] = False
    doc["analysis"]["frequency"]["step"] = step
    if causal:
        doc["analysis"]["damping"] = {"model": "causal"}
    result = chain.run(validate(doc).to_solver())
    out = {}
    for s in result.series:
        if s.kind == "time_history" or len(s.axes) != 1:
            continue
        if not (
            s.name.startswith(("contact_force.third_octave", "track.receptance", "slab."))
            or "receiver" in s.name
        ):
            continue
        v = np.asarray(s.values)
        with np.errstate(divide="ignore"):
            out[s.name] = v.astype(float) if s.kind == "band_spectrum" else 20 * np.log10(abs(v))
    return out, result.summary


def _max_shift_dB(doc: dict, step: str) -> tuple[float, dict]:
    hyst, _ = _fd_levels(doc, False, step)
    caus, summary = _fd_levels(doc, True, step)
    assert hyst.keys() == caus.keys() and hyst
    shift = 0.0
    for name, a in hyst.items():
        ok = np.isfinite(a) & np.isfinite(caus[name])
        shift = max(shift, float(np.max(np.abs(caus[name][ok] - a[ok]), initial=0.0)))
    return shift, summary


#: the rigid-base shared scenarios (frequency domain ~0.1-0.4 s each on a 5x coarser grid)
RIGID_BASE = (
    "ballasted_flat_300kmh",
    "ballasted_two_layer_continuous",
    "metro_slab_resilient_wheel",
    "metro_slab_steel_wheel",
    "slab_track_flat_300kmh",
)
COARSE_STEP = {"ballasted_two_layer_continuous": "10 Hz"}


#: measured at loss factors x 0.1 (load ~13, benchmarks/causal_damping_shift.py --scale 0.1)
#: 0.77 / 3.49 / 0.51 / 0.51 / 1.26 dB; x 0.01: 0.07 / 2.05 / 0.07 / 0.07 / 0.88 dB
SMALL_ETA_BOUND_DB = 4.0
#: where the largest change is broadband (not on a lightly damped resonance peak)
BROADBAND = ("ballasted_flat_300kmh", "metro_slab_resilient_wheel", "metro_slab_steel_wheel")


@pytest.mark.parametrize("name", RIGID_BASE)
def test_causal_results_stay_close_to_hysteretic_for_small_loss_factors(name):
    """Every rigid-base shared scenario runs with ``analysis.damping.model: causal``; with its
    loss factors scaled by 0.1 the largest change of any compared series (contact-force
    third octaves, track and slab receptances) against hysteretic damping is below
    SMALL_ETA_BOUND_DB; where the change is broadband it falls about tenfold again at 0.01
    (first order in eta, Bode's relation: at most 0.25 x). On a lightly damped resonance
    peak it does not: the causal storage stiffness moves the peak by ~(1 / pi) eta
    ln(f / f_ref) f, a fixed fraction of its half-width eta f / 2 whatever eta is, so the
    narrow-band dB change there stays O(1) (two_layer 550 Hz, slab_track 900 Hz slab mode).
    The summary states the model and a ladder flat within 2 %."""
    doc = load_raw(name)
    step = COARSE_STEP.get(name, "5 Hz")
    tenth, summary = _max_shift_dB(_scaled(doc, 0.1), step)
    assert summary["damping.model"] == "causal"
    assert summary["damping.loss_factor_deviation"] <= 0.02
    assert tenth < SMALL_ETA_BOUND_DB
    if name in BROADBAND:
        hundredth, _ = _max_shift_dB(_scaled(doc, 0.01), step)
        assert hundredth <= 0.25 * tenth
