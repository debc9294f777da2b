"""NORM contact in the time domain and the contact filter in the frequency domain.

Both domains must see the same effective roughness (issue 12): for a corrugation of
wavenumber ``k`` the distributed (NORM) contact responds like a point (Hertz) contact
to the roughness times ``H(k a) = sin(k a)/(k a)`` (solver.contact_filter, eq. 1; a the
Hertz semi-axis along the track). The interaction is linear at 20 um of roughness
against ~0.1 mm of static approach, so the dynamic force's RMS ratio NORM / Hertz is
``|H|`` and the frequency domain's contact filter lowers the force band by ``20 log10|H|``.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from app.schema import validate
from solver.chain import run
from solver.contact_filter import amplitude_filter
from solver.time_domain.vector_fit import remembered
from tests.conftest import load_raw

WAVELENGTH = 0.03  # [m], corrugation shorter than 5 patch lengths
#: the vector fits of the module's runs (vector_fit.remembered): the Hertz, NORM and
#: smooth NORM runs fit the same track's receptances at the same speed and sample rate
#: (the contact is not an argument of the fit), the same poles bit for bit; the runs
#: that share them are in one xdist group (reads_runs)
FITS: dict = {}


def _scenario(contact: str, contact_filter: bool = False, roughness=True):
    doc = load_raw("ballasted_two_layer_continuous")
    doc["excitation"] = (
        {"roughness": [{"type": "sinusoid", "wavelength": f"{WAVELENGTH} m", "amplitude": "20 um"}]}
        if roughness
        else {}
    )
    doc["analysis"]["frequency"] = {"min": "10 Hz", "max": "2000 Hz", "step": "5 Hz"}
    td = doc["analysis"]["time_domain"]
    td.update({"track_length": "1.2 m", "sample_rate": "20 kHz", "contact": contact})
    doc["analysis"]["contact_filter"] = contact_filter
    return validate(doc).to_solver()


@pytest.fixture(scope="module")
def runs():
    with remembered(FITS):
        return {c: run(_scenario(c)) for c in ("hertz", "norm")}


#: the tests that read ``runs`` (9.3 s of CPU) or its fits (FITS) run in one xdist
#: worker: each worker that ran one of them computed the module fixture again
reads_runs = pytest.mark.xdist_group("test_time_domain_norm.runs")


def _dynamic_rms(result, p0=75e3):
    f = result.get("contact_force.time").values
    steady = f[f.size // 3 :]  # past the start-up transient
    return float(np.std(steady - p0))


@reads_runs
@pytest.mark.slow(cpu_s=1.2)  # the fixture's CPU: the group's scheduling weight
def test_norm_over_hertz_is_the_contact_filter(runs):
    a = runs["norm"].summary["norm_hertz_semi_axes_m"][0]
    h = abs(float(amplitude_filter(2 * np.pi / WAVELENGTH, a)))
    ratio = _dynamic_rms(runs["norm"]) / _dynamic_rms(runs["hertz"])
    assert 20 * np.log10(ratio) == pytest.approx(20 * np.log10(h), abs=0.3)
    assert runs["norm"].summary["norm_steps_at_grid_edge"] == 0


@reads_runs
def test_norm_result_carries_the_roughness_used(runs):
    lines = runs["norm"].get("roughness.lines.time")
    assert lines.values.shape[1] == 10  # the default 10 elements across, correlated
    point = runs["hertz"].get("roughness.time").values
    assert np.max(np.abs(point)) == pytest.approx(20e-6, rel=1e-3)


@reads_runs
def test_frequency_domain_contact_filter_lowers_the_force_by_the_filter(runs):
    # without the filter: the module's Hertz run, the same scenario (_scenario("hertz"));
    # with it, the frequency-domain interaction alone (the core of solver.chain.run, which
    # writes the band and the semi-axis before the time-domain step that reads neither)
    plain = runs["hertz"].get("contact_force.third_octave")
    with_filter = _scenario("hertz", contact_filter=True)
    td = dataclasses.replace(with_filter.analysis.time_domain, enabled=False)
    analysis = dataclasses.replace(with_filter.analysis, time_domain=td)
    filt_run = run(dataclasses.replace(with_filter, analysis=analysis))
    filt = filt_run.get("contact_force.third_octave")
    a = filt_run.summary["contact_filter_semi_axis_m"]
    h_db = 20 * np.log10(abs(float(amplitude_filter(2 * np.pi / WAVELENGTH, a))))
    band = np.argmax(plain.values)
    assert filt.values[band] - plain.values[band] == pytest.approx(h_db, abs=0.05)


@reads_runs
@pytest.mark.slow(cpu_s=0.3)
def test_smooth_norm_rests_on_the_static_load():
    with remembered(FITS):
        result = run(_scenario("norm", roughness=False))
    f = result.get("contact_force.time").values
    assert np.allclose(f, 75e3, rtol=1e-9)
    # a smooth continuous track: the rail deflects by its static amount only
    daf = result.summary["rail_displacement_dynamic_amplification_factor"]
    assert daf == pytest.approx(1.0, abs=1e-6)


@reads_runs
def test_corrugation_amplifies_the_rail_displacement(runs):
    assert runs["hertz"].summary["rail_displacement_dynamic_amplification_factor"] > 1.001
