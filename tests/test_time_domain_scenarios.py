"""Wheel flats on the two wheel-flat scenarios: the trends of the wheel-flat study.

``ballasted_flat_300kmh`` and ``slab_track_flat_300kmh`` (quarter bogie, 98 kN, fresh
flat, Hertz contact) through the real schema, track and vehicle models. To keep the
suite fast the runs use 25 kHz sampling and a 10 m run (three impacts, the first at
3 m) instead of 50 kHz and 30 m; at 50 kHz the peak force of the 2 mm flat on ballast
differs by 0.3 % (572.1 vs 570.2 kN, 9 m runs), which changes none of the trends.
The kernels (one per track and speed) are built once per module and the flat depth is
varied on the same prepared run; the module's tests run in one xdist worker, so that
they are built once per test run (each worker built them again: the slab track's alone
cost ~16 s of CPU in each).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from tests.conftest import SCENARIOS

schema = pytest.importorskip("app.schema")

from app.schema import solver_scenario  # noqa: E402
from solver.time_domain.loop import run_fast  # noqa: E402
from solver.time_domain.simulate import excitation, prepare  # noqa: E402
from solver.track import build_track  # noqa: E402
from solver.vehicle import build_vehicle  # noqa: E402

# one xdist worker (the prepared runs below are shared); 26 s of CPU for the module's
# nine tests in one process (load ~5), for the scheduling of the costliest first
pytestmark = [pytest.mark.xdist_group("test_time_domain_scenarios"), pytest.mark.slow(cpu_s=0.9)]

FS = 25e3
RUN = 10.0  # [m]


def _scenario(name, speed_kmh=None, depth=None):
    sc = solver_scenario(schema.load_scenario(SCENARIOS / f"{name}.json"))
    td = dataclasses.replace(sc.analysis.time_domain, sample_rate=FS, track_length=RUN)
    sc = dataclasses.replace(sc, analysis=dataclasses.replace(sc.analysis, time_domain=td))
    if speed_kmh is not None:
        sc = dataclasses.replace(sc, speed=speed_kmh / 3.6)
    if depth is not None:
        wf = dataclasses.replace(sc.excitation.wheel_flat, depth=depth)
        sc = dataclasses.replace(sc, excitation=dataclasses.replace(sc.excitation, wheel_flat=wf))
    return sc


_PREPARED = {}


def _prepared(name, speed_kmh=300.0):
    key = (name, speed_kmh)
    if key not in _PREPARED:
        sc = _scenario(name, speed_kmh)
        _PREPARED[key] = (sc, prepare(sc, build_track(sc.track), build_vehicle(sc.vehicle)))
    return _PREPARED[key]


def _peak_and_min(name, depth, speed_kmh=300.0):
    """Peak and least total contact force [N] for a fresh flat of ``depth`` [m]."""
    sc, prep = _prepared(name, speed_kmh)
    r, _ = excitation(_scenario(name, speed_kmh, depth), prep.x, 0.0)
    hist = run_fast(dataclasses.replace(prep.problem, roughness=r))
    total = hist.force[0] + prep.problem.static_loads[0]
    return total.max(), total.min()


@pytest.mark.parametrize("name", ["ballasted_flat_300kmh", "slab_track_flat_300kmh"])
def test_two_mm_flat_loses_contact(name):
    """A 2 mm fresh flat at 300 km/h makes the wheel leave the rail (the force is zero
    for a while) and then strike it at several times the static load (wheel-flat
    study; Wu & Thompson 2002: loss of contact above ~1 mm at high speed)."""
    peak, least = _peak_and_min(name, 2e-3)
    assert least == 0.0
    assert peak > 3.0 * 98e3


@pytest.mark.parametrize("name", ["ballasted_flat_300kmh", "slab_track_flat_300kmh"])
def test_peak_force_grows_with_flat_depth(name):
    """Peak impact force grows with flat depth, 0.5 to 2 mm (wheel-flat study; Newton &
    Clark 1979): strictly increasing, each step by more than 2 %."""
    peaks = [_peak_and_min(name, d)[0] for d in (0.5e-3, 1.0e-3, 1.5e-3, 2.0e-3)]
    assert np.all(np.diff(peaks) > 0.02 * np.asarray(peaks[:-1]))


def test_peak_force_grows_with_speed_on_ballast():
    """At high speed the peak force of a 2 mm flat grows with speed (wheel-flat study):
    150, 200 and 300 km/h on the ballasted track, strictly increasing."""
    peaks = [_peak_and_min("ballasted_flat_300kmh", 2e-3, v)[0] for v in (150.0, 200.0, 300.0)]
    assert np.all(np.diff(peaks) > 0.0)


def test_slab_track_peak_exceeds_ballasted():
    """The stiffer, less resilient slab track sees a higher impact force than the
    ballasted track for the same 2 mm flat at 300 km/h (the wheel-flat study's
    finding); by more than 5 %."""
    slab = _peak_and_min("slab_track_flat_300kmh", 2e-3)[0]
    ballast = _peak_and_min("ballasted_flat_300kmh", 2e-3)[0]
    assert slab > 1.05 * ballast


def test_smooth_wheel_sees_sleeper_passing_on_ballast():
    """Smooth wheel and rail on the discretely supported ballasted track at 300 km/h:
    the contact force varies at the sleeper-passing frequency ``v / a`` = 138.9 Hz and
    its harmonic (parametric excitation, DESIGN §2.2; Nordborg 2002), each line 20 dB
    above the spectrum midway between the harmonics."""
    sc, prep = _prepared("ballasted_flat_300kmh")
    hist = run_fast(dataclasses.replace(prep.problem, roughness=np.zeros_like(prep.x)))
    force = hist.force[0][hist.force.shape[1] // 4 :]
    spec = np.abs(np.fft.rfft((force - force.mean()) * np.hanning(force.size)))
    freq = np.fft.rfftfreq(force.size, prep.dt)
    f_sp = sc.speed / sc.track.sleeper_spacing
    for harmonic in (1, 2):
        line = spec[np.abs(freq - harmonic * f_sp) < 0.1 * f_sp].max()
        mid = np.abs(freq - (harmonic + 0.5) * f_sp) < 0.1 * f_sp
        assert 20.0 * np.log10(line / np.median(spec[mid])) > 20.0
