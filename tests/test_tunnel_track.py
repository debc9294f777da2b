"""The slab track on the tunnel invert (solver.tunnel.track) and the whole tunnel chain.

References: with the tunnel made rigid, the track is the slab_beam on a rigid base,
whose exact receptance is the residue sum of solver.track.continuous (Knothe & Grassie
1993); the tunnel's flexibility only adds compliance under the slab support.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from app.schema import validate
from solver.chain import run
from solver.track import build_track
from solver.tunnel.build import build_tunnel_track

DATA = Path(__file__).parent / "data" / "tunnel"


@pytest.fixture(scope="module")
def light():
    doc = json.loads((DATA / "tunnel_halfspace_tiny.json").read_text())
    return validate(doc).to_solver()


def test_rigid_tunnel_gives_the_slab_beam_on_a_rigid_base(light, monkeypatch):
    """Invert flexibility set to zero: rail point and transfer receptances within 0.2 %
    of the closed-form slab_beam track (rule, spline and track algebra)."""
    track = build_tunnel_track(light)
    monkeypatch.setattr(
        track.tunnel, "invert_kernel", lambda f, n_modes=None: 0.0 * track.tunnel.quadrature(f).xi
    )
    f = np.array([3.0, 40.0, 150.0, 400.0])
    x = np.array([0.0, 2.5, 10.0])
    got = track.transfer_receptance(f, 0.0, x)
    exact = build_track(light.track).transfer_receptance(f, 0.0, x)
    assert np.abs(got - exact).max() < 2e-3 * np.abs(exact[:, 0]).min()


def test_tunnel_adds_compliance_at_low_frequency(light):
    """Below the slab-support resonance the tunnel and soil in series make the rail
    softer than on a rigid base (static limit of springs in series)."""
    track = build_tunnel_track(light)
    f = np.array([4.0, 10.0])
    tunnel = np.abs(track.transfer_receptance(f, 0.0, [0.0])[:, 0])
    rigid = np.abs(build_track(light.track).transfer_receptance(f, 0.0, [0.0])[:, 0])
    assert np.all(tunnel > 1.02 * rigid)


def test_light_tunnel_scenario_runs_end_to_end(light):
    """All series of CONTRACT §6.1 for a tunnel: invert receptance, wall and surface
    receivers, with the ring-mode report in the summary."""
    result = run(light)
    names = {s.name for s in result.series}
    for name in (
        "track.receptance",
        "tunnel.invert_receptance",
        "receiver.wall.transfer",
        "receiver.wall.third_octave",
        "receiver.above.transfer",
        "contact_force.per_roughness",
    ):
        assert name in names
    s = result.summary
    assert s["track_foundation"].startswith("tunnel")
    # the ring-mode count the convergence check settled on (10 given), and its report
    n = s["tunnel.convergence_ring_modes"]
    assert n >= 10 and s["tunnel.ring_modes_computed"] == n + 1
    assert 0 < s["tunnel.ring_modes_needed"] <= n + 1
    assert np.isfinite(s["tunnel.convergence_dB"])
    assert 0 < s["critical_speed_m_s"] <= s["critical_speed.soil_shear_speed_m_s"]
    inv = result.get("tunnel.invert_receptance").values
    assert np.all(np.isfinite(inv)) and np.all(np.abs(inv) > 0)
    wall = result.get("receiver.wall.transfer").values
    assert np.all(np.isfinite(wall))
    # ring-mode truncation that does not hold 1 % is a warning in the result
    if s["tunnel.ring_mode_last5_change"] > s["tunnel.ring_mode_tolerance"]:
        assert any("ring modes" in w for w in result.warnings)


def test_not_a_knot_spline_is_scipys():
    """The tunnel's own not-a-knot spline against scipy's CubicSpline (the same
    interpolant, de Boor 1978 ch. IV): within 1e-13 of the largest, complex values with
    two columns and one, inside and outside the nodes (measured 4e-16..1.4e-15)."""
    from scipy.interpolate import CubicSpline

    from solver.tunnel.track import not_a_knot_spline

    rng = np.random.default_rng(1)
    x = np.sort(rng.uniform(0.0, 10.0, 60))
    y = np.exp(1j * x)[:, None] * np.array([1.0, 2.0 + 1j]) + 0.01 * rng.normal(size=(60, 2))
    xq = np.linspace(-0.5, 10.5, 777)
    for v in (y, y[:, 0]):
        ref = CubicSpline(x, v, axis=0)(xq)
        assert np.abs(not_a_knot_spline(x, v, xq) - ref).max() < 1e-13 * np.abs(ref).max()
