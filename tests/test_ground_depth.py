"""Receivers at depth z > 0 in the (layered) ground (issue 9, CONTRACT §6.1 ``receivers``
``z``): the depth kernel, its static limit, the track on the ground's depth receivers."""

from __future__ import annotations

import copy
import json
from dataclasses import replace

import numpy as np
import pytest

from app.schema import ScenarioError, validate
from solver.chain import run
from solver.ground import GroundKernel, complex_medium, layered, surface_green
from solver.ground import halfspace as hs
from solver.scenario import Ground, Medium
from solver.track_ground.coupled import CoupledTrack
from tests.conftest import SHARED
from tests.test_track_ground import BALLASTED, HALFSPACE, TWO_LAYER, _point_track

NEXT = SHARED / "scenarios-next/ballasted_soft_ground_train.json"
METRO = SHARED / "scenarios-next/metro_tunnel_resilient_wheel.json"
SOIL = Medium(200.0, 400.0, 1800.0, 0.05, 0.05)


@pytest.mark.parametrize("frequency", [0.0, 5.0, 80.0])
def test_depth_kernel_of_the_layer_matrices_is_lambs_closed_form(frequency):
    """The vertical displacement at depth z per vertical surface traction, from the layer
    stiffness matrices with an interface put at z (Kausel & Roesset 1981), against the
    closed form of a homogeneous half-space, ``a [(2k^2 - k_s^2) e^{-az} - 2k^2 e^{-bz}]
    / (mu F)`` (down-going P and SV waves, Graff 1975 sec. 6.4), whose static limit is
    Boussinesq's ``[2 (1 - nu) + k z] e^{-kz} / (2 mu k)``: the half-space alone and
    split into two identical layers (z inside the first, at the interface, in the
    half-space). Measured agreement 1e-9; tolerance 1e-7."""
    m = complex_medium(SOIL)
    omega = 2.0 * np.pi * frequency
    k_s = omega / 200.0
    k = np.geomspace(0.01, 6.0, 40) if frequency == 0 else k_s * np.geomspace(0.05, 30.0, 60)
    split = [replace(m, thickness=1.5), replace(m, thickness=2.0)]
    for z in (0.4, 1.5, 3.5, 7.0):
        closed = hs.depth_flexibility(m, omega, k, z)
        for stack in ([], split):
            got = layered.flexibility_at_depth(stack, m, omega, k, z)
            assert np.max(np.abs(got / closed - 1)) < 1e-7, (z, len(stack))
    if frequency == 0.0:
        nu, mu = m.poisson_ratio, m.shear_modulus
        for z in (0.4, 3.5):
            boussinesq = (2.0 * (1.0 - nu) + k * z) * np.exp(-k * z) / (2.0 * mu * k)
            got = layered.flexibility_at_depth(split, m, 0.0, k, z)
            assert np.max(np.abs(got / boussinesq - 1)) < 1e-7


@pytest.mark.parametrize("frequency", [0.5, 5.0, 80.0])
def test_compiled_layer_matrices_equal_the_array_form_and_lambs_closed_form(frequency):
    """The compiled loop of the layer matrices (solver.ground.layered_fast, what
    GroundKernel uses at f > 0) against the array form (solver.ground.layered) on a
    two-layer ground, and on the half-space split into two identical layers against
    the closed form, surface and depth; measured 1e-11, tolerance 1e-8."""
    m = complex_medium(SOIL)
    split = Ground(
        halfspace=SOIL, layers=(replace(SOIL, thickness=1.5), replace(SOIL, thickness=2.0))
    )
    omega = 2.0 * np.pi * frequency
    k = omega / 200.0 * np.geomspace(1e-3, 30.0, 80)
    two = GroundKernel(TWO_LAYER)
    for z in (0.0, 0.4, 3.0, 3.5):
        array = layered.flexibility_at_depth(two.layers, two.halfspace, omega, k, z)
        assert np.max(np.abs(two.flexibility(frequency, k, depth=z) / array - 1)) < 1e-8
        closed = hs.depth_flexibility(m, omega, k, z)
        got = GroundKernel(split).flexibility(frequency, k, depth=z)
        assert np.max(np.abs(got / closed - 1)) < 1e-8


def test_depth_kernel_at_zero_depth_is_the_surface_kernel():
    """z -> 0 of the depth kernel is the surface kernel N(k) (layered and half-space)."""
    m = complex_medium(SOIL)
    omega = 2.0 * np.pi * 20.0
    k = np.linspace(0.05, 3.0, 50)
    surface = hs.surface_flexibility(m, omega, k)
    assert np.max(np.abs(hs.depth_flexibility(m, omega, k, 0.0) / surface - 1)) < 1e-10
    layers, half = GroundKernel(TWO_LAYER).layers, GroundKernel(TWO_LAYER).halfspace
    n0 = layered.surface_flexibility(layers, half, omega, k)
    n_small = layered.flexibility_at_depth(layers, half, omega, k, 1e-6)
    assert np.max(np.abs(n_small / n0 - 1)) < 1e-5


def test_low_frequency_green_function_at_depth_is_boussinesq():
    """For k_s R <= 1e-3 the vertical displacement at depth z below a point r of the
    surface is Boussinesq's ``P [2 (1 - nu) + z^2 / R^2] / (4 pi mu R)``, R = sqrt(r^2 +
    z^2) (Johnson 1985, Contact Mechanics, eq. 3.22b), up to the dynamic correction of
    order k_s R: tolerance 0.3 %. Run on the half-space split into two identical layers,
    so the layer matrices' depth kernel at low frequency is what is integrated."""
    ground = Ground(halfspace=SOIL, layers=(replace(SOIL, thickness=2.5),))
    r = np.array([0.0, 1.0, 4.0])
    cm = complex_medium(SOIL)
    nu, mu = cm.poisson_ratio, cm.shear_modulus
    for z in (1.0, 2.5, 5.0):
        big_r = np.hypot(r, z)
        frequency = 1e-3 * 200.0 / (2.0 * np.pi * big_r.max())
        g = surface_green(ground, frequency, r, depth=z)
        static = (2.0 * (1.0 - nu) + (z / big_r) ** 2) / (4.0 * np.pi * mu * big_r)
        assert np.allclose(g, static, rtol=3e-3, atol=0.0), z


def test_depth_receiver_of_a_point_track_is_the_point_green_function_at_depth():
    """A track of negligible bending stiffness and mass on a half-space (both rails: 2 F
    on a 0.4 m strip) seen at depth z = 1 and 4 m, 5-20 m aside: the 2.5D strip sums at
    depth against the Hankel transform of the same depth kernel (the point Green's
    function at depth), within 2 % (the strip's width lowers the Rayleigh wave by
    sinc(k_R b), 1.2 % at 40 Hz; measured 0.1-0.5 % at 2-10 Hz)."""
    track = CoupledTrack(_point_track(0.4), HALFSPACE, 0.4)
    r = np.array([5.0, 10.0, 20.0])
    for z in (1.0, 4.0):
        points = np.column_stack([np.zeros(r.size), r, np.full(r.size, z)])
        for f in (2.0, 10.0, 40.0):
            got = track.receiver_transfer([f], points)[0, :, 0]
            ref = 2.0 * surface_green(HALFSPACE, f, r, depth=z)
            assert np.max(np.abs(got / ref - 1)) < 0.02, (z, f)


def test_slow_moving_load_at_depth_is_boussinesqs_static_field():
    """A constant load moving slowly (2 m/s) on a half-space: at depth z below a point
    beside the load the quasi-static displacement is the static point-load field at
    depth, 2 [2 (1 - nu) + z^2/R^2] / (4 pi mu R) for a unit force on each rail
    (Boussinesq; Johnson 1985 eq. 3.22b). Tolerance 3 % (as on the surface)."""
    track = CoupledTrack(_point_track(), HALFSPACE, 1.0)
    cm = complex_medium(HALFSPACE.halfspace)
    nu, mu = cm.poisson_ratio, cm.shear_modulus
    y, z = np.array([6.0, 12.0]), np.array([3.0, 3.0])
    points = np.column_stack([np.zeros(2), y, z])
    got = track.quasi_static_response(2.0, points, np.array([0.0]))[:, 0]
    big_r = np.hypot(y, z)
    static = 2.0 * np.real((2.0 * (1.0 - nu) + (z / big_r) ** 2) / (4.0 * np.pi * mu * big_r))
    assert np.max(np.abs(got / static - 1)) < 0.03


def test_depth_receivers_tend_to_the_surface_receivers():
    """z -> 0: the ballasted track on the two-layer ground seen at 8 and 16 m, at depth
    0.1 and 0.01 m against the surface: the difference falls in proportion to z (the
    displacement's depth gradient; measured 4.4 % -> 0.5 % at 30 Hz, 16 m) and is below
    1 % at 1 cm."""
    track = CoupledTrack(BALLASTED, TWO_LAYER, 3.0)
    y = np.array([8.0, 16.0])
    f = np.array([5.0, 30.0])
    surface = track.receiver_transfer(f, np.column_stack([np.zeros(2), y]))
    dev = []
    for z in (0.1, 0.01):
        deep = track.receiver_transfer(f, np.column_stack([np.zeros(2), y, np.full(2, z)]))
        dev.append(np.max(np.abs(deep / surface - 1)))
    assert dev[1] < 0.01
    assert 5.0 < dev[0] / dev[1] < 20.0


def test_depth_receiver_is_continuous_across_a_layer_interface():
    """Displacement is continuous across the 3 m interface of the two-layer ground: a
    receiver 1 mm above, at and 1 mm below it agree within 1e-3 (measured 3e-4 at 30 Hz,
    where the depth gradient over 2 mm is of that order)."""
    track = CoupledTrack(BALLASTED, TWO_LAYER, 3.0)
    for f in (5.0, 30.0):
        u = [
            track.receiver_transfer([f], np.array([[0.0, 8.0, z]]))[0, 0, 0]
            for z in (3.0 - 1e-3, 3.0, 3.0 + 1e-3)
        ]
        assert abs(u[0] / u[2] - 1) < 1e-3 and abs(u[1] / u[0] - 1) < 1e-3


def _next() -> dict:
    if not NEXT.exists():
        pytest.skip("shared scenarios-next not available")
    return json.loads(NEXT.read_text())


def _error_paths(doc) -> list[str]:
    with pytest.raises(ScenarioError) as exc:
        validate(doc)
    return [p for p, _ in exc.value.errors]


def test_negative_depth_is_refused_naming_the_field():
    doc = _next()
    doc["receivers"][0]["z"] = "-1 m"
    assert "receivers[0].z" in _error_paths(doc)


def test_depth_in_a_tunnel_lining_is_refused_naming_receivers():
    """Soil receivers at depth round a tunnel are computed (tests/test_tunnel_depth.py);
    one inside the tunnel's outer radius is a 422 naming ``receivers`` (message names
    receivers[i].z)."""
    if not METRO.exists():
        pytest.skip("shared scenarios-next not available")
    doc = json.loads(METRO.read_text())
    doc["receivers"][1]["z"] = "2 m"
    validate(doc)
    doc["receivers"][1]["z"] = "18 m"  # 2 m above the axis, inside the 3 m outer radius
    with pytest.raises(ScenarioError) as exc:
        validate(doc)
    assert any(p.startswith("receivers") for p, _ in exc.value.errors)
    assert "receivers[1].z" in str(exc.value.errors)


def test_scenario_with_depth_receivers_runs():
    """The next scenario (on a 20 Hz grid) with its 8 m receiver copied to 4 m depth:
    every receiver series, finite, with the pass-by metrics; the depth receiver's
    transfer differs from the surface one's and its position is reported."""
    doc = _next()
    deep = copy.deepcopy(doc["receivers"][0])
    deep.update(name="r8_deep", z="4 m")
    doc["receivers"] = [doc["receivers"][0], deep]
    doc["analysis"]["frequency"]["step"] = "20 Hz"
    result = run(validate(doc).to_solver())
    series = {s.name: s for s in result.series}
    for s in result.series:
        assert np.all(np.isfinite(s.values)), s.name
    surf, dz = series["receiver.r8.transfer"], series["receiver.r8_deep.transfer"]
    assert dz.attrs["position_m"] == [0.0, 8.0, 4.0]
    assert np.max(np.abs(dz.values / surf.values - 1)) > 0.05
    assert "receiver.r8_deep.ppv" in result.summary
