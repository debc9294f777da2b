"""The pipe-in-pipe tunnel model against closed forms and limits (issue 10).

References: Lamé's pressurised cavity; Love's ring frequencies (Leissa 1973, Vibration of
Shells, NASA SP-288, eq. 2.28 for n >= 2 and sec. 2.3 for the breathing mode); Stokes'
full-space Green's function (Aki & Richards 2002, eq. 4.23); the rigid cylinder in plane
strain written here independently with Hankel functions.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.special import h2vp, hankel2

from solver.ground.media import ComplexMedium
from solver.tunnel.cavity import cavity_stiffness
from solver.tunnel.fullspace import stokes_green
from solver.tunnel.model import TunnelModel
from solver.tunnel.pip import Lining, PipeInPipe, horizontal_at, vertical_at
from solver.tunnel.shell import shell_stiffness
from solver.tunnel.wavenumber import tunnel_quadrature


def _soil(cs=309.0, cp=944.0, rho=2000.0, eta=0.1):
    """Soil of Forrest & Hunt's examples by wave speeds (values assumed here for the limits)."""
    return ComplexMedium(rho * cs**2 * (1 + 1j * eta), rho * cp**2 * (1 + 1j * eta), rho, None)


def test_cavity_static_breathing_stiffness_is_lame():
    """n = 0, xi -> 0, w -> 0: pressure p on a cavity wall moves it p a / (2 mu) (Lamé)."""
    soil = _soil(eta=0.0)
    a = 3.0
    k = cavity_stiffness(soil, 2 * np.pi * 1e-4, 1e-7, 0, a)
    assert k[0, 0].real == pytest.approx(2 * soil.shear_modulus.real / a, rel=1e-6)


@pytest.mark.parametrize("n", [2, 3, 4, 6])
def test_shell_in_plane_ring_frequencies_are_loves(n):
    """Inextensional ring modes w^2 = D n^2 (n^2-1)^2 / (rho h a^4 (n^2+1)), h/a = 1/60."""
    e, nu, rho, a, h = 50e9, 0.3, 2500.0, 3.0, 0.05
    k = shell_stiffness(e, nu, a, h, 0.0, n)
    w2 = np.sort(np.abs(np.linalg.eigvals(k / (rho * h))))
    d = e * h**3 / (12 * (1 - nu**2))
    love = d * n**2 * (n**2 - 1) ** 2 / (rho * h * a**4 * (n**2 + 1))
    # Flügge and Love differ by O(h^2/a^2) = 3e-4 here
    assert w2[0] == pytest.approx(love, rel=2e-4)


def test_shell_breathing_and_beam_modes():
    """n = 0 at xi = 0: w^2 = E / (rho a^2 (1 - nu^2)); n = 1 at small xi: the Euler beam
    ``w^2 = E I xi^4 / m = E a^2 xi^4 / (2 rho)`` of a thin tube (within the shell's
    Poisson coupling, 0.3 % at xi a = 0.03)."""
    e, nu, rho, a, h = 50e9, 0.3, 2500.0, 3.0, 0.05
    w2 = np.abs(np.linalg.eigvals(shell_stiffness(e, nu, a, h, 0.0, 0) / (rho * h)))
    assert w2.max() == pytest.approx(e / (rho * a**2 * (1 - nu**2)), rel=1e-4)
    xi = 0.01
    w2 = np.sort(np.abs(np.linalg.eigvals(shell_stiffness(e, nu, a, h, xi, 1) / (rho * h))))
    assert w2[0] == pytest.approx(e * a**2 * xi**4 / (2 * rho), rel=3e-3)


@pytest.mark.parametrize(
    "f, r, theta_deg, x", [(40.0, 15.0, 0.0, 0.0), (40.0, 15.0, 90.0, 0.0), (25.0, 10.0, 60.0, 8.0)]
)
def test_small_cavity_far_field_is_stokes(f, r, theta_deg, x):
    """A vertical force spread evenly round a 2 cm cavity radiates Stokes' field within 1 %.

    The cavity scatters O((k a)^2) ~ 1e-4; what is tested is the soil's potentials,
    the ring-mode algebra and the wavenumber integral, in all three directions.
    """
    soil = _soil(eta=0.05)
    a = 0.02
    pip = PipeInPipe(Lining(a, 0.0, 1.0, 0.3, 1.0), soil, shell=False)
    w = 2 * np.pi * f
    k_s = w / 309.0
    rule = tunnel_quadrature(k_s, 0.05, w / 309.0, 3 * k_s, x_max=20.0)
    load = np.zeros((3, 3))
    load[1, 0] = 1 / (2 * np.pi * a)  # t_z uniform: t_r = t_z cos, t_theta = -t_z sin
    load[1, 1] = -1 / (2 * np.pi * a)
    amp = pip.soil_amplitudes(w, rule.xi, pip.solve(w, rule.xi, load))
    modes = pip.soil_modes_at(w, rule.xi, amp, r)
    th = np.radians(theta_deg)
    uz = rule.inverse(vertical_at(modes, th)[:, 0], np.array([x]))[0]
    uy = rule.inverse(horizontal_at(modes, th)[:, 0], np.array([x]))[0]
    g = stokes_green(soil, w, np.array([x, r * np.sin(th), r * np.cos(th)]))
    assert abs(uz - g[2, 2]) < 0.01 * abs(g[2, 2])
    assert abs(uy - g[1, 2]) < 0.01 * max(abs(g[1, 2]), 1e-3 * abs(g[2, 2]))


def test_vanishing_lining_tends_to_the_cavity():
    """A 1 mm lining of concrete on the cavity wall: invert receptance within 1 % of the
    unlined cavity loaded at its wall (Forrest & Hunt 2006, the full-space cavity limit)."""
    soil = _soil()
    thin = TunnelModel(Lining(3.0, 0.001, 50e9, 0.3, 2500.0), soil, n_modes=20)
    bare = TunnelModel(Lining(3.0, 0.001, 50e9, 0.3, 2500.0), soil, n_modes=20)
    bare.pip = PipeInPipe(bare.lining, soil, shell=False)
    f = np.array([5.0, 40.0, 120.0])
    h_thin, h_bare = thin.invert_receptance(f), bare.invert_receptance(f)
    assert np.abs(h_thin / h_bare - 1).max() < 0.01


def _rigid_cylinder_stiffness(soil: ComplexMedium, omega: float, a: float) -> complex:
    """Plane-strain dynamic stiffness [N/m per m] of a rigid massless cylinder translating
    in an elastic full space, from outgoing 2D potentials ``H1^(2)`` (exp(+i w t)).

    phi = A H1(k_p r) cos, psi = B H1(k_s r) sin; the wall follows u_r = U cos,
    u_theta = -U sin; the force is pi a (sigma_rr - sigma_rtheta) amplitudes.
    """
    mu, lam, rho = soil.shear_modulus, soil.lame_lambda, soil.density
    kp = omega / soil.compression_wave_speed
    ks = omega / soil.shear_wave_speed
    hp, hs = hankel2(1, kp * a), hankel2(1, ks * a)
    dhp, dhs = h2vp(1, kp * a), h2vp(1, ks * a)
    ddhp = h2vp(1, kp * a, 2)
    ddhs = h2vp(1, ks * a, 2)
    m = np.array([[kp * dhp, hs / a], [-hp / a, -ks * dhs]])
    amp_a, amp_b = np.linalg.solve(m, np.array([1.0, -1.0]))
    ur = amp_a * kp * dhp + amp_b * hs / a
    ut = -amp_a * hp / a - amp_b * ks * dhs
    dur = amp_a * kp**2 * ddhp + amp_b * (ks * dhs / a - hs / a**2)
    dut = -amp_a * (kp * dhp / a - hp / a**2) - amp_b * ks**2 * ddhs
    s_rr = -lam * kp**2 * amp_a * hp + 2 * mu * dur
    s_rt = mu * (-ur / a + dut - ut / a)
    del rho
    return -np.pi * a * (s_rr - s_rt)


@pytest.mark.parametrize("f", [5.0, 30.0, 100.0])
def test_stiff_lining_moves_as_a_rigid_cylinder(f):
    """n = 1 at xi = 0 (plane strain): a lining 1000 x stiffer than concrete translates as a
    rigid cylinder with the lining's mass, ``U = F / (K_rigid - m w^2)``, within 0.5 %."""
    soil = _soil()
    lin = Lining(2.75, 0.25, 50e12, 0.3, 2500.0)
    pip = PipeInPipe(lin, soil)
    w = 2 * np.pi * f
    modes = pip.invert_modes(w, np.array([1e-9]), 3)
    u_pip = modes[0, 1, 0]  # radial n = 1 amplitude: the translation of the section
    mass = 2 * np.pi * lin.mid_radius * lin.thickness * lin.density
    u_rigid = 1.0 / (_rigid_cylinder_stiffness(soil, w, lin.outer_radius) - mass * w**2)
    assert abs(u_pip / u_rigid - 1) < 5e-3


def test_invert_receptance_converges_in_wavenumber_and_ring_modes():
    """The default rule against one three times finer: 0.1 %; 30 ring modes report where
    the sum converged and the invert point receptance moves < 1.5 % up to 60 modes."""
    soil = _soil()
    lin = Lining(2.75, 0.25, 50e9, 0.3, 2500.0)
    f = np.array([4.0, 60.0, 180.0])
    base = TunnelModel(lin, soil)
    h = base.invert_receptance(f)
    fine = TunnelModel(lin, soil, refine=3.0).invert_receptance(f)
    assert np.abs(fine / h - 1).max() < 1e-3
    more = TunnelModel(lin, soil, n_modes=60).invert_receptance(f)
    assert np.abs(more / h - 1).max() < 0.015
    report = base.ring_modes_needed(f, np.radians([90.0]))
    assert 5 < report["needed"] <= 31 and report["computed"] == 31


@pytest.mark.parametrize("shell", [True, False])
def test_compiled_modes_and_amplitudes_are_the_numpy_path(shell):
    """The fused kernel (:meth:`PipeInPipe.invert_modes_and_amplitudes`) against the
    numpy path (:meth:`~PipeInPipe.invert_modes`, then
    :meth:`~PipeInPipe.soil_amplitudes`): the same formulas, the wall modes within 1e-10
    and the potentials within 1e-8 of the largest (measured 7e-16..4e-11 and up to 1.2e-9,
    the most for the unlined cavity at 0.5 Hz, where the cavity's matrices cancel most)."""
    soil = _soil()
    pip = PipeInPipe(Lining(2.75, 0.25, 50e9, 0.3, 2500.0, 0.02), soil, shell=shell)
    for f in (0.5, 20.0, 150.0):
        w = 2 * np.pi * f
        xi = np.linspace(0.0, 12.0, 97)
        modes, amp = pip.invert_modes_and_amplitudes(w, xi, 24)
        ref = pip.invert_modes(w, xi, 24)
        ref_amp = pip.soil_amplitudes(w, xi, ref)
        assert np.abs(modes - ref).max() < 1e-10 * np.abs(ref).max()
        assert np.abs(amp - ref_amp).max() < 1e-8 * np.abs(ref_amp).max()
