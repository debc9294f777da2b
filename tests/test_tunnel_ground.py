"""The tunnel's field carried to the ground surface (solver.tunnel.halfspace_correction).

References: the plane-wave expansion of K_n (Gradshteyn & Ryzhik 3.961.2 with the
raising operator of Abramowitz & Stegun 9.6.26) against the cylindrical field itself;
the free-surface doubling of vertically incident waves; a homogeneous ground split
into layers of the same medium; the deep-tunnel limit (the surface above a deep tunnel
sees twice the full-space field of near-vertical waves).
"""

from __future__ import annotations

import numpy as np
import pytest

from solver.ground.media import ComplexMedium
from solver.tunnel.halfspace_correction import (
    incident_field,
    incident_field_plain,
    stack_response,
)
from solver.tunnel.model import TunnelModel
from solver.tunnel.pip import Lining, PipeInPipe, horizontal_at, vertical_at
from solver.tunnel.wavenumber import panel_quadrature


def _soil(cs=309.0, cp=944.0, rho=2000.0, eta=0.1, thickness=None):
    return ComplexMedium(rho * cs**2 * (1 + 1j * eta), rho * cp**2 * (1 + 1j * eta), rho, thickness)


LINING = Lining(2.75, 0.25, 50e9, 0.3, 2500.0)


@pytest.mark.parametrize("y", [0.0, 4.0, 10.0])
def test_plane_wave_expansion_reproduces_the_cylindrical_field(y):
    """At a plane 6 m above the axis, all three displacement components within 1e-4."""
    soil = _soil()
    pip = PipeInPipe(LINING, soil)
    w = 2 * np.pi * 30.0
    xi = np.array([0.05, 0.3, 0.8])
    amp = pip.soil_amplitudes(w, xi, pip.invert_modes(w, xi, 30))
    depth = 6.0
    rule = panel_quadrature(np.linspace(0.0, 12.0, 400))
    inc = incident_field(soil, w, xi, amp, LINING.outer_radius, depth, rule.xi)
    r, th = np.hypot(y, depth), np.arctan2(y, -depth)
    modes = pip.soil_modes_at(w, xi, amp, r)
    uz = vertical_at(modes, th)[:, 0]
    ux = (modes[..., 2] * np.cos(np.arange(31) * th)).sum(-1)
    pz = (inc[..., 2] * np.cos(rule.xi * y)) @ rule.weight
    px = (inc[..., 0] * np.cos(rule.xi * y)) @ rule.weight
    assert np.abs(pz / uz - 1).max() < 1e-4
    assert np.abs(px / ux - 1).max() < 1e-4
    if y > 0:
        uy = horizontal_at(modes, th)[:, 0]
        py = 1j * (inc[..., 1] * np.sin(rule.xi * y)) @ rule.weight
        assert np.abs(py / uy - 1).max() < 1e-4


def test_free_surface_doubles_vertically_incident_waves():
    """Homogeneous half-space, k -> 0: u_surface = 2 u_incident (P and SV)."""
    resp = stack_response([], _soil(), 2 * np.pi * 20.0, np.array([1e-6]))
    assert resp[0, 1] == pytest.approx(2.0, rel=1e-6)
    assert abs(resp[0, 0]) < 1e-5


def test_layers_of_the_host_medium_change_nothing():
    """Ground split into a 6 m layer of the same soil over the half-space: the surface
    kernel of a tunnel at 15 m equals the homogeneous one within 0.1 % (the stack
    assembly, the mirror traction and the depth of the incident plane)."""
    soil = _soil()
    f, y = 25.0, np.array([0.0, 12.0])
    one = TunnelModel(LINING, soil, n_modes=20, axis_depth=15.0).surface_kernel(f, y)
    two = TunnelModel(
        LINING, soil, n_modes=20, axis_depth=15.0, layers=(_soil(thickness=6.0),)
    ).surface_kernel(f, y)
    rule = TunnelModel(LINING, soil, n_modes=20).quadrature(f)
    a, b = rule.inverse(one.T), rule.inverse(two.T)
    assert np.abs(b / a - 1).max() < 1e-3


def test_deep_tunnel_surface_tends_to_twice_the_full_space_field():
    """Above a tunnel 120 m deep the waves arrive near-vertically: the surface response
    at x = 0 tends to twice the full-space field there (free-surface doubling); within
    3 % at k_s d ~ 100, and closer than at 30 m depth."""
    soil = _soil(eta=0.05)
    f = 40.0
    w = 2 * np.pi * f

    def ratio(depth):
        model = TunnelModel(LINING, soil, n_modes=12, axis_depth=depth)
        rule, modes = model.block(f)
        surf = rule.inverse(model.surface_kernel(f, np.array([0.0]))[:, 0])
        amp = model.pip.soil_amplitudes(w, rule.xi, modes)
        full = rule.inverse(
            vertical_at(model.pip.soil_modes_at(w, rule.xi, amp, depth), np.pi)[:, 0]
        )
        return abs(surf / (2 * full) - 1)

    deep, shallow = ratio(120.0), ratio(30.0)
    assert deep < 0.03
    assert deep < shallow


@pytest.mark.parametrize("f", [15.0, 60.0])
def test_adaptive_surface_rules_agree_with_the_plain_reference(f):
    """The fast surface kernel (evanescent wavenumbers skipped, fine k_y panels and stack
    nodes only over the propagating waves) against the plain reference (every PiP node,
    uniformly fine rules): within 1e-3 above the tunnel and 15 m aside, for a tunnel
    under a soft layer (the metro study's layering, shortened)."""
    soil = _soil(cs=140.0, cp=290.0, eta=0.1)
    top = _soil(cs=120.0, cp=400.0, rho=1750.0, eta=0.2, thickness=6.0)
    model = TunnelModel(LINING, soil, n_modes=10, axis_depth=12.0, layers=(top,))
    y = np.array([0.0, 15.0])
    rule = model.quadrature(f)
    fast = rule.inverse(model.surface_kernel(f, y).T)
    plain = rule.inverse(model.surface_kernel(f, y, adaptive=False).T)
    assert np.abs(fast / plain - 1).max() < 1e-3


def test_compiled_incident_field_is_the_numpy_path():
    """The fused incident-field kernel against its numpy reference
    (:func:`incident_field_plain`, the same formulas): within 1e-12 of the largest."""
    soil = _soil()
    pip = PipeInPipe(LINING, soil)
    w = 2 * np.pi * 30.0
    xi = np.array([0.0, 0.05, 0.3, 0.8, 3.0])
    amp = pip.soil_amplitudes(w, xi, pip.invert_modes(w, xi, 30))
    ky = np.linspace(0.0, 6.0, 301)
    fast = incident_field(soil, w, xi, amp, LINING.outer_radius, 6.0, ky)
    plain = incident_field_plain(soil, w, xi, amp, LINING.outer_radius, 6.0, ky)
    assert np.abs(fast - plain).max() < 1e-12 * np.abs(plain).max()


@pytest.mark.parametrize("n_layers", [0, 2])
def test_compiled_stack_is_the_layered_matrices(n_layers):
    """The compiled stack solution against the numpy assembly of
    :mod:`solver.ground.layered`'s layer and half-space matrices (``plain``): within
    1e-8 of the largest from 0.5 to 200 Hz (measured 1e-14 at 200 Hz, 2e-9 at 0.5 Hz,
    where k up to 30 rad/m is 10^3 k_s and the matrices cancel)."""
    from solver.tunnel.halfspace_correction import _stack_solution

    soil = _soil(cs=140.0, cp=290.0, eta=0.2)
    layers = [
        _soil(cs=120.0, cp=400.0, rho=1750.0, eta=0.2, thickness=12.0),
        _soil(cs=250.0, cp=900.0, rho=2150.0, eta=0.04, thickness=2.3),
    ][:n_layers]
    k = np.linspace(0.0, 30.0, 301)
    for f in (0.5, 20.0, 200.0):
        fast = _stack_solution(layers, soil, 2 * np.pi * f, k)
        plain = _stack_solution(layers, soil, 2 * np.pi * f, k, plain=True)
        assert np.abs(fast - plain).max() < 1e-8 * np.abs(plain).max()
