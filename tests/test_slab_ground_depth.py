"""Receivers at depth z > 0 under and beside the slab on the ground (issue 9, CONTRACT
§6.1 ``receivers`` ``z``): the ground field of the slab's modal traction seen through
the depth kernel ``N_z`` (solver.slab_ground.slab.SlabGround.surface_from_modal),
against Boussinesq at low frequency, the point Green's function at depth, the spatial
superposition of the traction, continuity and the surface limit."""

from __future__ import annotations

import copy
import json
from dataclasses import replace

import numpy as np
import pytest
from scipy.interpolate import CubicSpline

from app.schema import ScenarioError, validate
from solver.ground import complex_medium, surface_green
from solver.scenario import Ground, Medium, SlabPlate
from solver.slab_ground.model import Discretisation, SlabOnGround
from tests.conftest import SHARED

SOIL = Medium(150.0, 300.0, 1800.0, 0.04, 0.04)
COMPACT = SlabPlate(2.0, 2.0, 0.5, 30e9, 0.2, 2500.0, 0.02, 0.0)
SOFT = Medium(160.0, 600.0, 1200.0, 0.03, 0.03)
SMALL = SlabPlate(10.0, 4.0, 0.3, 25e9, 0.3, 2500.0, 0.03, 1.0)
TRAM = SHARED / "scenarios/tram_slab_soft_ground.json"


def _boussinesq(medium: Medium, r: np.ndarray, z: np.ndarray) -> np.ndarray:
    """Static vertical displacement at depth z below a point r from a unit vertical
    surface point force, ``[2 (1 - nu) + z^2 / R^2] / (4 pi mu R)`` (Johnson 1985,
    Contact Mechanics, eq. 3.22b), with the complex (hysteretic) moduli."""
    cm = complex_medium(medium)
    big_r = np.hypot(r, z)
    return (2.0 * (1.0 - cm.poisson_ratio) + (z / big_r) ** 2) / (
        4.0 * np.pi * cm.shear_modulus * big_r
    )


@pytest.fixture(scope="module")
def compact():
    """The 2 x 2 m slab (no rail) on a half-space, and the same half-space split into
    two identical layers (so the layer matrices' depth kernel is what is integrated)."""
    split = Ground(SOIL, layers=(replace(SOIL, thickness=1.5), replace(SOIL, thickness=3.0)))
    return SlabOnGround(COMPACT, Ground(SOIL), None, 20.0), SlabOnGround(COMPACT, split, None, 20.0)


def test_low_frequency_depth_field_of_a_compact_slab_is_boussinesq(compact):
    """At 0 Hz a unit force on the 2 x 2 m slab passes on to the ground as a whole; seen
    at depth 3-20 m below points 8-20 m away the field is Boussinesq's point-force field
    at depth (Johnson 1985 eq. 3.22b) within 0.3 % (measured 0.001-0.12 %), half-space
    (Lamb's closed form at depth) and the split layers (layer matrices with an interface
    at z) alike. Right under the slab the footprint's size effect is O((a/z)^2): measured
    0.79 % at z = 10 m and 0.20 % at 20 m, so the deviation must fall as 1/z^2 (ratio
    3-5) and be below 0.3 % at 20 m."""
    points = np.array(
        [[0.0, 0.0, 10.0], [0.0, 0.0, 20.0], [15.0, 0.0, 10.0], [0.0, 20.0, 20.0], [8.0, 6.0, 3.0]]
    )
    ref = _boussinesq(SOIL, np.hypot(points[:, 0], points[:, 1]), points[:, 2])
    for model in compact:
        w = model.surface_response(np.array([0.0]), points, x_load=1e-12)[0]
        dev = np.abs(w / ref - 1)
        assert np.all(dev[1:] < 3e-3), dev
        assert 3.0 < dev[0] / dev[1] < 5.0, dev


def test_far_depth_field_of_a_compact_slab_is_the_point_green_function_at_depth(compact):
    """At 2 and 5 Hz (wavelength 30-75 m) the 2 x 2 m slab seen from 30-40 m acts as a
    point force: the field at depth 3 and 8 m must be the point Green's function at
    depth (solver.ground.green: an independent real-axis Hankel transform of the same
    depth kernel), as on the surface (tests/test_slab_ground.py): size effects
    O((k_R a)^2) ~ 0.5 % (measured 0.7-0.8 %), tolerance 1 %."""
    model = compact[0]
    f = np.array([2.0, 5.0])
    r = np.array([30.0, 40.0])
    for z in (3.0, 8.0):
        points = np.array([[30.0, 0.0, z], [0.0, 40.0, z]])
        w = model.surface_response(f, points, x_load=1e-12)
        green = np.array([surface_green(Ground(SOIL), ff, r, depth=z) for ff in f])
        assert np.allclose(w, green, rtol=0.01, atol=0.0), z


def _superposed(ground: Ground, model: SlabOnGround, s: np.ndarray, f: float, point, n=(80, 32)):
    """``sum_j s_j int Phi_j(x', y') G_z(|P - (x', y')|) dA'``: the modal traction
    integrated over the slab against the point Green's function at depth (Gauss rule,
    ``G_z`` tabulated in R and splined; it is smooth for z > 0)."""
    x, y, z = point
    lx, ly = model.slab.length, model.slab.width
    tx, wx = np.polynomial.legendre.leggauss(n[0])
    ty, wy = np.polynomial.legendre.leggauss(n[1])
    xs, ys = 0.5 * lx * tx, 0.5 * ly * ty
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    weight = np.outer(0.5 * lx * wx, 0.5 * ly * wy).ravel()
    sigma = s @ model.modes.shape(gx.ravel(), gy.ravel())  # traction [Pa per N]
    r = np.hypot(x - gx.ravel(), y - gy.ravel())
    r_tab = np.linspace(0.0, r.max() * 1.001, 600)
    g_tab = surface_green(ground, f, r_tab, depth=z)
    g = CubicSpline(r_tab, g_tab.real)(r) + 1j * CubicSpline(r_tab, g_tab.imag)(r)
    return np.sum(weight * sigma * g)


def test_depth_field_is_the_spatial_superposition_of_the_modal_traction():
    """The field at depth of the slab's traction ``sigma = sum_j s_j Phi_j`` (a 10 x 4 m
    slab on soft ground, unit point force at (0.5, 0.4)), through the radial weights of
    the depth kernel, against the same traction integrated over the slab's area with the
    point Green's function at depth (solver.ground.green): under the slab (z 0.5-2 m)
    and beside it, at 10 and 40 Hz. The two differ by the traction's wavenumbers beyond
    the radial quadrature's k_max (12.8 rad/m; they reach z = 0.5 m as exp(-k_max z)
    and are small there) and by the area rule: measured 2e-5 at z = 0.5 m under the
    slab and 1e-7 deeper or beside it; tolerance 1e-3."""
    ground = Ground(SOFT)
    model = SlabOnGround(SMALL, ground, None, 40.0, Discretisation(mode_factor=1.5))
    points = np.array([[1.0, 0.5, 0.5], [3.0, 1.0, 2.0], [-2.0, -1.5, 1.0], [0.0, 5.0, 1.0]])
    f = np.array([10.0, 40.0])
    phi = model.modes.shape([0.5], [0.4])
    for sl, q, s in model.base.solve_chunks(f, phi):
        got = model.base.surface_from_modal(f[sl], q[:, :, 0], s[:, :, 0], points)
        for i, fi in enumerate(f[sl]):
            ref = np.array([_superposed(ground, model, s[i, :, 0], fi, p) for p in points])
            assert np.max(np.abs(got[i] / ref - 1)) < 1e-3, fi


def test_depth_receivers_beside_the_slab_tend_to_the_surface_receivers():
    """z -> 0 beside the slab: the field at depth 10, 1 and 0.1 mm against the surface
    field (the same radial weights with the surface kernel); the difference falls in
    proportion to z (the depth gradient: measured 9.9 %, 1.07 %, 0.11 % at 30 Hz, 8 m)
    and is below 0.2 % at 1 mm."""
    model = SlabOnGround(SMALL, Ground(SOFT), None, 40.0, Discretisation(mode_factor=1.5))
    xy = np.array([[0.0, 8.0], [5.0, 10.0]])
    f = np.array([5.0, 30.0])
    surface = model.surface_response(f, xy, x_load=1e-12)
    dev = []
    for z in (0.1, 0.01, 0.001):
        deep = model.surface_response(f, np.column_stack([xy, np.full(2, z)]), x_load=1e-12)
        dev.append(np.abs(deep / surface - 1))
    assert np.max(dev[2]) < 2e-3
    assert np.all((8.0 < dev[0] / dev[1]) & (dev[0] / dev[1] < 12.0))
    assert np.all((8.0 < dev[1] / dev[2]) & (dev[1] / dev[2] < 12.0))


def test_depth_field_is_continuous_across_a_layer_interface():
    """A 3 m soft layer over a stiffer half-space: the field delta above and delta below
    the interface, under and beside the slab, differs in proportion to delta (the depth
    gradient; no jump): measured 2.5e-3 at delta = 1 mm and 2.5e-4 at 0.1 mm (30 Hz,
    under the slab); ratio 8-12, below 3e-4 at 0.1 mm."""
    layer = Medium(120.0, 260.0, 1800.0, 0.05, 0.05, thickness=3.0)
    ground = Ground(Medium(250.0, 500.0, 1900.0, 0.04, 0.04), layers=(layer,))
    model = SlabOnGround(SMALL, ground, None, 30.0, Discretisation(mode_factor=1.5))
    f = np.array([5.0, 30.0])

    def across(delta: float) -> np.ndarray:
        u = [
            model.surface_response(f, np.array([[1.0, 0.5, z], [0.0, 8.0, z]]), x_load=1e-12)
            for z in (3.0 - delta, 3.0 + delta)
        ]
        return np.abs(u[0] / u[1] - 1)

    wide, narrow = across(1e-3), across(1e-4)
    assert np.max(narrow) < 3e-4
    assert np.all((8.0 < wide / narrow) & (wide / narrow < 12.0))


def _tram() -> dict:
    if not TRAM.exists():
        pytest.skip("shared scenarios not available")
    return json.loads(TRAM.read_text())


def test_depth_receivers_validate_on_a_slab_on_ground_track():
    """A receiver at depth on the tram slab's track validates (it was a 422 naming
    receivers[i].z); a negative depth is still refused naming the field."""
    doc = _tram()
    doc["receivers"][1]["z"] = "2 m"
    assert validate(doc).receivers[1].z == pytest.approx(2.0)
    bad = copy.deepcopy(doc)
    bad["receivers"][1]["z"] = "-2 m"
    with pytest.raises(ScenarioError) as exc:
        validate(bad)
    assert any(p == "receivers[1].z" for p, _ in exc.value.errors)


def test_depth_receivers_reach_the_series_and_the_convergence_check(monkeypatch):
    """Through the model chain's slab route (build_slab_on_ground, slab_series) a depth
    receiver gets its transfer with its depth in ``position_m``, is not ``on_slab``, and
    differs from the surface point above it; the convergence check gets every receiver
    with its depth; a receiver so shallow under the slab that the traction's truncated
    wavenumbers reach it (exp(-k_max z) > 1e-3) is a warning."""
    from types import SimpleNamespace

    from solver.slab_ground import convergence, slab_series
    from solver.slab_ground.model import build_slab_on_ground
    from tests.test_slab_series import _scenario

    seen = {}

    def fake_converge(make, d, grid, x0, points, names):
        seen["points"], seen["names"] = points, names
        model = make(Discretisation(mode_factor=1.5), None)
        model.convergence = {}
        return model

    monkeypatch.setattr(convergence, "converge", fake_converge)
    base = _scenario()
    rec = base.receivers[3]
    receivers = (
        rec,
        replace(rec, name="deep_off", z=3.0),
        replace(rec, name="deep_on", y=1.5, z=1.0),
        replace(rec, name="shallow_on", y=1.5, z=0.01),
    )
    scenario = replace(
        base,
        receivers=receivers,
        analysis=replace(base.analysis, frequency_max=20.0, frequency_step=4.0),
    )
    model = build_slab_on_ground(scenario)
    # every receiver goes to the convergence check, with its depth
    assert seen["names"] == [r.name for r in receivers] and seen["points"].shape == (4, 3)
    assert seen["points"][:, 2].tolist() == [rec.z or 0.0, 3.0, 1.0, 0.01]
    # only the receiver the truncated wavenumbers reach is warned about (k_max z < 7)
    assert model.quadrature.k_max * 1.0 > 7.0
    assert [w.split(" at ")[0] for w in model.warnings] == ["receiver shallow_on"]
    f = scenario.analysis.frequencies
    fd = SimpleNamespace(frequency=f, force_psd=None, force_per_roughness=None)
    series = {s.name: s for s in slab_series(scenario, model, fd)}
    surf, deep = series[f"receiver.{rec.name}.transfer"], series["receiver.deep_off.transfer"]
    assert deep.attrs["position_m"] == [rec.x, rec.y, 3.0]
    assert series["receiver.deep_on.transfer"].attrs["on_slab"] is False
    assert np.all(np.isfinite(deep.values))
    assert np.min(np.abs(deep.values / surf.values - 1)) > 0.01


def test_the_convergence_check_measures_a_depth_receiver():
    """The real check (one refinement step) reports a change for a receiver at depth,
    finite and in the per-output list, like a surface receiver's."""
    from solver.slab_ground.model import build_slab_on_ground
    from tests.test_slab_series import _scenario

    base = _scenario()
    rec = base.receivers[3]
    scenario = replace(
        base,
        receivers=(rec, replace(rec, name="deep_off", z=3.0)),
        analysis=replace(base.analysis, frequency_max=20.0, frequency_step=4.0),
    )
    model = build_slab_on_ground(scenario, check_convergence=True)
    per_output = model.convergence["slab.convergence_per_output_dB"]
    assert "deep_off" in per_output and rec.name in per_output
    assert "slab.convergence_receivers_not_checked" not in model.convergence
