"""Receivers at depth in the soil round a tunnel (issue 9 on issue 10's tunnel).

The field at a point (y, z) of the soil is the PiP full-space field there (Forrest &
Hunt 2006, J. Sound Vib. 294, eqs. 11-14: the soil's potentials at the point's radius
and angle from the axis) plus the field the free surface and the layers send back down
(Hussein, François, Schevenels, Hunt, Talbot & Degrande 2014, J. Sound Vib. 333: the
PiP field carried through the ground's stiffness matrices, the cavity's re-scattering
of it neglected); in the layers above the tunnel's medium, the stack's whole field at
an interface put at that depth (Kausel & Roesset 1981, Bull. Seism. Soc. Am. 71, sec. 3).

References checked here: z -> 0 against the surface receiver (the plane-wave expansion
of the incident field, Gradshteyn & Ryzhik 3.961.2, against the cylindrical field plus
the reflection); the two paths met at a layer interface and inside a layer of the host's
own medium (continuity of the displacement; a homogeneous ground cut in two changes
nothing); the soil on the lining's outer surface against the wall (continuity of
displacement soil/lining, Forrest & Hunt 2006 eq. 20); a very deep tunnel against the
full-space PiP field at the point; a small stiff tunnel deep in the ground against
Stokes' full-space Green's function (Kausel 2006, Fundamental Solutions in
Elastodynamics, sec. 5.1; Aki & Richards 2002 eq. 4.23). Tolerances: a few times the
errors measured (stated per test).
"""

from __future__ import annotations

import copy
import json
from pathlib import Path

import numpy as np
import pytest

from app.schema import ScenarioError, validate
from solver.ground.media import ComplexMedium
from solver.tunnel.fullspace import stokes_green
from solver.tunnel.halfspace_correction import downgoing_vertical
from solver.tunnel.model import TunnelModel
from solver.tunnel.pip import Lining, vertical_at
from tests.conftest import SHARED

DATA = Path(__file__).parent / "data" / "tunnel"
LINING = Lining(2.75, 0.25, 50e9, 0.3, 2500.0)


def _soil(cs=309.0, cp=944.0, rho=2000.0, eta=0.1, thickness=None):
    return ComplexMedium(rho * cs**2 * (1 + 1j * eta), rho * cp**2 * (1 + 1j * eta), rho, thickness)


def _at(model: TunnelModel, f: float, points, x: float = 0.0) -> np.ndarray:
    """Receiver displacement per unit invert force at distance ``x`` along the tunnel."""
    rule = model.quadrature(f)
    return rule.inverse(model.point_kernel(f, np.asarray(points, float)).T, np.array([x]))[:, 0]


def _surface(model: TunnelModel, f: float, y, x: float = 0.0) -> np.ndarray:
    rule = model.quadrature(f)
    return rule.inverse(model.surface_kernel(f, np.asarray(y, float)).T, np.array([x]))[:, 0]


def test_downgoing_propagator_is_the_identity_at_the_top_and_decays():
    """``downgoing_vertical`` at depth 0 is (0, 1); at k -> 0 (vertical incidence) a
    vertical displacement travels as the P wave ``exp(-i k_p z)``."""
    soil = _soil()
    w = 2 * np.pi * 20.0
    k = np.array([1e-7, 0.3, 2.0])
    p_rho, p_z = downgoing_vertical(soil, w, k, 0.0)
    assert np.abs(p_rho).max() < 1e-12 and np.abs(p_z - 1).max() < 1e-12
    k_p = soil.wavenumbers(w)[0]
    _, p_z = downgoing_vertical(soil, w, np.array([1e-7]), 7.0)
    assert p_z[0] == pytest.approx(np.exp(-1j * k_p * 7.0), rel=1e-6)


@pytest.mark.parametrize("f", [10.0, 40.0])
def test_shallow_receiver_tends_to_the_surface_receiver(f):
    """Homogeneous half-space, tunnel at 15 m: the point at depth z (the cylindrical
    field at the point plus the reflected field carried down) against the surface
    receiver (the plane-wave expansion through the free surface), above the tunnel and
    12 m aside, at 0 and 6 m along it. The difference falls linearly with z (the
    vertical strain at a free surface, ~k_s u per metre: measured 1.2e-3 / 1.2e-4 /
    1.1e-5 at 10 Hz, 8.3e-3 / 8.5e-4 / 1.0e-4 at 40 Hz for z = 1 cm / 1 mm / 0.1 mm)
    to the two paths' quadrature difference, 0.4e-6..2.4e-5 at z = 1e-6 m."""
    model = TunnelModel(LINING, _soil(), n_modes=16, axis_depth=15.0)
    for x in (0.0, 6.0):
        surf = _surface(model, f, [0.0, 12.0], x)

        gap = {
            z: np.abs(_at(model, f, [[0.0, z], [12.0, z]], x) / surf - 1)
            for z in (1e-6, 1e-4, 1e-3)
        }
        assert gap[1e-6].max() < 1e-4
        assert np.all(gap[1e-3] > 5.0 * gap[1e-4])


def test_layer_interface_joins_the_two_paths():
    """Tunnel at 14 m under a 6 m soft layer: 10 um above the layer's base (the stack's
    field) and 10 um below it (PiP field plus the reflection) agree within 2e-4
    (continuity of displacement at the interface; measured 1.1e-5 above the tunnel,
    3.9e-5 10 m aside; 1.2e-3 / 3.6e-3 at +-1 mm, the strain across the interface)."""
    soil = _soil(cs=200.0, cp=500.0, eta=0.06)
    top = _soil(cs=120.0, cp=400.0, rho=1750.0, eta=0.1, thickness=6.0)
    model = TunnelModel(LINING, soil, n_modes=14, axis_depth=14.0, layers=(top,))
    f = 25.0
    above = _at(model, f, [[0.0, 6.0 - 1e-5], [10.0, 6.0 - 1e-5]])
    below = _at(model, f, [[0.0, 6.0 + 1e-5], [10.0, 6.0 + 1e-5]])
    assert np.abs(above / below - 1).max() < 2e-4


def test_a_layer_of_the_host_medium_changes_nothing_at_depth():
    """The homogeneous ground cut at 8 m into a layer of the same soil: at 4 m depth the
    layer path (the stack's field) equals the host path (PiP field plus reflection)
    within 1e-4 (measured 1.1e-5), at two offsets (an independent check of both)."""
    soil = _soil()
    f = 30.0
    one = TunnelModel(LINING, soil, n_modes=16, axis_depth=18.0)
    two = TunnelModel(LINING, soil, n_modes=16, axis_depth=18.0, layers=(_soil(thickness=8.0),))
    pts = [[0.0, 4.0], [9.0, 4.0]]
    assert np.abs(_at(two, f, pts) / _at(one, f, pts) - 1).max() < 1e-4


@pytest.mark.parametrize("theta_deg", [0.0, 90.0])
def test_receiver_on_the_lining_is_the_wall(theta_deg):
    """A soil receiver on the lining's outer surface (at the invert's angle below the
    axis, and at the springline): its full-space part is the wall's displacement to
    round-off (the PiP coupling: the soil's wall displacement is the lining's; measured
    4e-15 / 1.4e-14), and the whole response, reflection included, within 1 % of the wall
    for a tunnel 60 m deep (the reflected field, which the wall receiver leaves out:
    measured 0.014 % at the invert, 0.39 % at the springline)."""
    depth = 60.0
    model = TunnelModel(LINING, _soil(eta=0.1), n_modes=24, axis_depth=depth)
    f = 30.0
    w = 2 * np.pi * f
    th = np.radians(theta_deg)
    r_o = LINING.outer_radius
    y, z = r_o * np.sin(th), depth + r_o * np.cos(th)
    rule, modes = model.block(f)
    amp = model.pip.soil_amplitudes(w, rule.xi, modes)
    soil_field = vertical_at(model.pip.soil_modes_at(w, rule.xi, amp, r_o), th)[:, 0]
    wall = model.wall_kernel(f, np.array([th]))[:, 0]
    assert np.abs(soil_field - wall).max() < 1e-12 * np.abs(wall).max()
    total = _at(model, f, [[y, z]])[0]
    assert abs(total / rule.inverse(wall) - 1) < 1e-2


def test_very_deep_tunnel_tends_to_the_full_space_field():
    """Tunnel 300 m deep: at points 8 m above, 10 m aside and 8 m below its axis the
    response (reflection included) is the full-space PiP field there within 5e-4
    (measured 1.7e-5..7.1e-5: the reflected field, damped over the ~600 m path)."""
    depth = 300.0
    soil = _soil(eta=0.05)
    model = TunnelModel(LINING, soil, n_modes=12, axis_depth=depth)
    f = 40.0
    w = 2 * np.pi * f
    pts = np.array([[0.0, depth - 8.0], [10.0, depth], [0.0, depth + 8.0]])
    rule, modes = model.block(f)
    amp = model.pip.soil_amplitudes(w, rule.xi, modes)
    full = []
    for y, z in pts:
        r, th = np.hypot(y, z - depth), np.arctan2(y, z - depth)
        at = model.pip.soil_modes_at(w, rule.xi, amp, r)
        full.append(rule.inverse(vertical_at(at, th)[:, 0]))
    assert np.abs(_at(model, f, pts) / np.array(full) - 1).max() < 5e-4


@pytest.mark.parametrize(
    "f, y, dz, x", [(40.0, 0.0, -12.0, 0.0), (25.0, 9.0, -6.0, 6.0), (40.0, 12.0, 0.0, 0.0)]
)
def test_small_stiff_tunnel_radiates_stokes_field(f, y, dz, x):
    """A 5 cm tube, much stiffer than the soil, 250 m deep: the soil 11-12 m from it
    (above, aside and along, level) moves as under a point force at the tube's axis (the
    rigid tube carries the invert force to its centre) by Stokes' G_zz within 1 %
    (measured 0.11-0.27 %: cavity scattering O((k a)^2) ~ 1e-5, the tube's bending
    spreading the force along x; the reflected field over the ~490 m path adds 0.05-0.07 %,
    0 at 600 m). What is tested is the depth path's full-space part, its angle and the
    reflection vanishing."""
    depth = 250.0
    soil = _soil(eta=0.05)
    tube = Lining(0.04, 0.01, 2e13, 0.25, 10.0)
    model = TunnelModel(tube, soil, n_modes=4, axis_depth=depth, x_max=20.0)
    w = 2 * np.pi * f
    u = _at(model, f, [[y, depth + dz]], x)[0]
    g = stokes_green(soil, w, np.array([x, y, dz]))
    assert abs(u / g[2, 2] - 1) < 0.01


# -- the chain and the schema ----------------------------------------------------------


def _tiny() -> dict:
    return json.loads((DATA / "tunnel_halfspace_tiny.json").read_text())


def test_depth_receivers_run_with_passby_and_metrics():
    """The tiny tunnel scenario with soil receivers at depth (beside the tunnel at its
    axis' depth, half-way up, and just below the surface) and a train: transfer, band
    spectrum, pass-by time history and metrics for each, finite; the position is
    reported with its depth; the 1 mm receiver within 1 % of the surface one (the
    vertical strain at the free surface moves it by ~k_s u per metre: ~0.1 % here)."""
    from solver.chain import run

    doc = _tiny()
    doc["analysis"]["frequency"] = {"min": "10 Hz", "max": "30 Hz", "step": "10 Hz"}
    doc["receivers"] = [
        {"name": "above", "x": "0 m", "y": "0 m", "quantity": "velocity"},
        {"name": "skin", "x": "0 m", "y": "0 m", "z": "0.001 m", "quantity": "velocity"},
        {"name": "side", "x": "0 m", "y": "8 m", "z": "20 m", "quantity": "velocity"},
        {"name": "mid", "x": "2 m", "y": "4 m", "z": "10 m", "quantity": "velocity"},
    ]
    doc["train"] = {"axles": [{"x": "0 m", "wheel_load": "50 kN"}]}
    result = run(validate(doc).to_solver())
    series = {s.name: s for s in result.series}
    for name in ("skin", "side", "mid"):
        for kind in ("transfer", "third_octave", "time", "quasi_static.time"):
            s = series[f"receiver.{name}.{kind}"]
            assert np.all(np.isfinite(s.values)), s.name
        for key in ("vlz_max_dB", "vdb_max", "ppv"):
            assert np.isfinite(result.summary[f"receiver.{name}.{key}"])
    assert series["receiver.side.transfer"].attrs["position_m"] == [0.0, 8.0, 20.0]
    skin, above = series["receiver.skin.transfer"].values, series["receiver.above.transfer"].values
    assert np.abs(skin / above - 1).max() < 1e-2
    qs_skin = series["receiver.skin.quasi_static.time"].values
    qs_above = series["receiver.above.quasi_static.time"].values
    assert np.abs(qs_skin - qs_above).max() < 2e-2 * np.abs(qs_above).max()


def _errors(doc) -> list[tuple[str, str]]:
    with pytest.raises(ScenarioError) as exc:
        validate(doc)
    return exc.value.errors


def test_depth_receiver_on_a_tunnel_validates():
    doc = _tiny()
    doc["receivers"].append(
        {"name": "deep", "x": "0 m", "y": "3 m", "z": "20 m", "quantity": "velocity"}
    )
    si = validate(doc).to_si()
    assert si["receivers"][-1]["z"] == 20.0


@pytest.mark.parametrize("y, z", [("0 m", "18 m"), ("2 m", "21 m"), ("0 m", "22.99 m")])
def test_receiver_inside_the_lining_is_refused_naming_z(y, z):
    """Inside the tunnel's outer radius (3 m round the axis at 20 m): a 422 naming
    receivers[i].z (the error sits on ``receivers``, as every receiver rule)."""
    doc = _tiny()
    doc["receivers"].append({"name": "inside", "x": "0 m", "y": y, "z": z, "quantity": "velocity"})
    errors = _errors(doc)
    assert any(p.startswith("receivers") and "receivers[2].z" in m for p, m in errors), errors
    assert any("outer radius 3 m" in m for _, m in errors), errors


def test_inside_the_lining_is_a_422_through_the_api():
    """The API refuses it with 422 naming the field (never a 500)."""
    from fastapi.testclient import TestClient

    from app.api import create_app
    from app.config import get_settings
    from app.db import migrate

    doc = _tiny()
    doc["receivers"].append(
        {"name": "inside", "x": "0 m", "y": "0 m", "z": "19 m", "quantity": "velocity"}
    )
    migrate()
    with TestClient(create_app(get_settings(), sweep=False)) as client:
        resp = client.post("/v1/validate", json=doc)
    assert resp.status_code == 422, resp.text
    assert "receivers[2].z" in resp.text


def test_depth_receiver_moving_load_tends_to_the_surface_one():
    """The slow moving load's steady response at 1 mm depth above the tunnel equals the
    surface receiver's within 1 % (the same reflection path at ``w = xi v``)."""
    from solver.tunnel.build import build_tunnel_track
    from solver.tunnel.passby import TunnelReceiver

    doc = _tiny()
    doc["receivers"].append(
        {"name": "skin", "x": "0 m", "y": "0 m", "z": "0.001 m", "quantity": "velocity"}
    )
    sc = validate(doc).to_solver()
    track = build_tunnel_track(sc)
    x = np.array([0.0, 4.0, -4.0])
    surf = TunnelReceiver(track, sc.receivers[1]).quasi_static_response(20.0, np.zeros((1, 2)), x)
    deep = TunnelReceiver(track, sc.receivers[2]).quasi_static_response(20.0, np.zeros((1, 2)), x)
    assert np.abs(deep - surf).max() < 1e-2 * np.abs(surf).max()


def test_metro_depth_receivers_validate():
    """The shared metro case with a receiver copied to 2 m and 25 m depth validates (it
    was refused: the tunnel gave surface receivers only)."""
    path = SHARED / "scenarios-next/metro_tunnel_resilient_wheel.json"
    if not path.exists():
        pytest.skip("shared scenarios-next not available")
    doc = json.loads(path.read_text())
    for depth in ("2 m", "25 m"):
        d = copy.deepcopy(doc)
        d["receivers"][1]["z"] = depth
        assert validate(d).to_si()["receivers"][1]["z"] == float(depth.split()[0])


@pytest.mark.parametrize("f", [15.0, 60.0])
def test_adaptive_depth_rules_agree_with_the_plain_reference(f):
    """The fast depth kernels (evanescent wavenumbers skipped by the decay over the
    waves' shortest path, fine k_y panels and stack nodes only over the propagating
    waves) against the plain reference (every PiP node, uniformly fine rules): within
    1e-3 in the layer, beside the tunnel and below it, under a soft layer (the metro
    study's layering, shortened; measured 1e-8..2.5e-5)."""
    soil = _soil(cs=140.0, cp=290.0, eta=0.1)
    top = _soil(cs=120.0, cp=400.0, rho=1750.0, eta=0.2, thickness=6.0)
    model = TunnelModel(LINING, soil, n_modes=10, axis_depth=12.0, layers=(top,))
    pts = np.array([[0.0, 3.0], [10.0, 12.0], [0.0, 17.0]])
    rule = model.quadrature(f)
    fast = rule.inverse(model.point_kernel(f, pts).T)
    plain = rule.inverse(model.point_kernel(f, pts, adaptive=False).T)
    assert np.abs(fast / plain - 1).max() < 1e-3
