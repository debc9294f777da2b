"""The resilient-wheel metro study's trends on its tunnel (issue 10), with its own
parameters (``metro_tunnel_resilient_wheel.json``: vehicle, track, soil, lining of the
study's Table 1; the slab-support stiffness and the axis depth are the scenario's
stated assumptions).

Study values, beside which ``benchmarks/tunnel_metro_study.py`` prints ours at 1 Hz
resolution (measured there: resilient -1.5 dB, rubber eta 0.4 -2.5 dB, rubber 62.6
kN/mm -3.1 dB, VLz rising with the unsprung mass 500 -> 800 kg; steel P2 80 Hz against
the study's ~63 Hz: not the assumed slab support, which moves it only within 74-86 Hz,
but the pad stiffness per rail (halved: 62.5 Hz) or the unsprung mass (1000 kg per
wheel: 65 Hz), the single-mass estimate on the given pad being 87 Hz; its
``p2_sensitivity`` prints these):
- resilient wheels lower the tunnel-wall VLz by 1.6 dB against steel wheels;
- softer rubber lowers it further (to -8 dB); more rubber damping by 2.7 dB;
- a heavier wheel raises it (worse above 600 kg).

Here the same comparison on a coarser grid (2 Hz steps to 160 Hz, 16 ring modes, the
springline receiver), asserting the directions and the size of the resilient-wheel
effect within the 1 dB that separates the grids.
"""

from __future__ import annotations

import json
from dataclasses import replace as dc_replace

import numpy as np
import pytest

from app.schema import load_scenario, solver_scenario, validate
from solver.contact import linear_contact_stiffness
from solver.interaction import frequency_domain, scenario_hertz_constant
from solver.track import build_track
from solver.tunnel.study import vehicle_variant, wall_levels
from solver.vehicle import build_vehicle
from tests.conftest import SHARED

METRO = SHARED / "scenarios-next/metro_tunnel_resilient_wheel.json"


@pytest.fixture(scope="module")
def levels():
    if not METRO.exists():
        pytest.skip("shared scenarios-next not available")
    doc = json.loads(METRO.read_text())
    doc["receivers"] = [r for r in doc["receivers"] if r["name"] == "wall"]
    doc["analysis"]["frequency"] = {"min": "2 Hz", "max": "160 Hz", "step": "2 Hz"}
    doc["track"]["tunnel"]["ring_modes"] = 16
    docs = {
        "steel": vehicle_variant(doc, resilient_wheel=None, wheelset_mass="700 kg"),
        "resilient": doc,
        "soft": vehicle_variant(doc, rubber_radial_stiffness="62.6 kN/mm"),
        "damped": vehicle_variant(doc, rubber_loss_factor=0.4),
        "600kg": vehicle_variant(doc, wheelset_mass="600 kg"),
        "800kg": vehicle_variant(doc, wheelset_mass="800 kg"),
    }
    scen = {k: validate(v).to_solver() for k, v in docs.items()}
    return wall_levels(scen["resilient"], scen)


def _vlz(levels, name):
    return levels[name]["wall.vlz_dB"]


def test_resilient_wheels_lower_the_wall_vlz_as_in_the_study(levels):
    """Study: -1.6 dB; accepted -0.6 to -2.6 dB."""
    change = _vlz(levels, "resilient") - _vlz(levels, "steel")
    assert -2.6 < change < -0.6


def test_softer_and_more_damped_rubber_lower_it_further(levels):
    assert _vlz(levels, "soft") < _vlz(levels, "resilient") - 0.5
    assert _vlz(levels, "damped") < _vlz(levels, "resilient") - 0.3


def test_heavier_wheels_raise_it(levels):
    assert _vlz(levels, "800kg") > _vlz(levels, "600kg") + 0.5


def test_resilient_wheels_lower_p2(levels):
    """The P2 resonance of the steel wheel lies in 50-100 Hz and resilient wheels move it
    down (study: ~63 Hz steel)."""
    assert 50.0 <= levels["steel"]["p2_frequency_Hz"] <= 100.0
    assert levels["resilient"]["p2_frequency_Hz"] < levels["steel"]["p2_frequency_Hz"]


def test_steel_p2_hangs_on_the_pad_stiffness_per_rail():
    """Issue 10, P2 76 Hz against the study's ~63 Hz, on the study's slab track (rigid
    base, metro_slab_steel_wheel.json). P2 of one 700 kg wheel on the rail's point
    receptance (``1 / |alpha_w + alpha_r + 1/k_H|`` at its peak) is the half car's 76 Hz
    within 1 Hz (the four wheels' coupling through the rail does not set it); a rigid
    slab support moves it < 3 Hz (measured +1.75 Hz: neither the assumed support nor
    more slab compliance reaches 63 Hz), while the pad stiffness per rail halved (as if
    the study's 1.6768e8 N/m^2 were for both rails) gives 60.75 Hz, within 3 Hz of the
    study. Measured values at 0.25 Hz resolution; tolerances 1 Hz and the bands above."""
    path = SHARED / "scenarios/metro_slab_steel_wheel.json"
    s = solver_scenario(load_scenario(path))
    vehicle = build_vehicle(s.vehicle)
    k_h = linear_contact_stiffness(scenario_hertz_constant(s), vehicle.static_loads)[0]
    f = np.arange(40.0, 110.0, 0.25)

    def single(track) -> float:
        a_r = build_track(track).transfer_receptance(f, 0.0, np.array([0.0]))[:, 0]
        a_w = -1.0 / (s.vehicle.wheelset_mass * (2.0 * np.pi * f) ** 2)
        return float(f[np.argmax(1.0 / np.abs(a_w + a_r + 1.0 / k_h))])

    half_car = frequency_domain(s, build_track(s.track), vehicle).summary["p2_frequency_Hz"]
    given = single(s.track)
    assert abs(given - half_car) <= 1.0
    rigid_slab = dc_replace(
        s.track,
        slab_support=dc_replace(
            s.track.slab_support, stiffness=1e3 * s.track.slab_support.stiffness
        ),
    )
    assert 0.0 <= single(rigid_slab) - given < 3.0
    halved = dc_replace(s.track, pad=dc_replace(s.track.pad, stiffness=0.5 * s.track.pad.stiffness))
    assert abs(single(halved) - 63.0) < 3.0
