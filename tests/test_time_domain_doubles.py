"""Closed-form test doubles for the time-domain tests, and checks of the doubles.

- :class:`EulerWinklerTrack`: an infinite Euler beam on a viscoelastic Winkler foundation,
  ``EI w'''' + m w_tt + c w_t + k w = F delta(x)``; transfer receptance by residues
  (the wavenumber integral of ``1 / (EI k^4 + k + i w c - m w^2)``), and the moving-frame
  receptance of a load moving at speed ``v`` (Fryba, Vibration of solids and structures
  under moving loads, 3rd ed. 1999, ch. 1 and 6; Mathews 1958) by the residues of its
  quartic dispersion polynomial.
- :class:`DiscreteSpringTrack`: an infinite Euler beam on discrete spring-dampers, exact
  by superposing the beam's Green's function over the support reactions (one N x N
  solve per frequency).
- :class:`MassVehicle`, :class:`QuarterBogieVehicle`: lumped vehicles with ``matrices()``.
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import scipy.integrate

from solver.scenario import (
    Analysis,
    Excitation,
    Mass,
    Rail,
    RoughnessComponent,
    Scenario,
    SlabPlate,
    Spring,
    TimeDomain,
    Track,
    Vehicle,
    WheelFlat,
)

EI = 6.42e6  # UIC 60 bending stiffness [N m^2]
MASS = 60.0  # [kg/m]


def beam_roots(d_over_ei: np.ndarray) -> np.ndarray:
    """The two roots with positive imaginary part of ``k^4 = -D/EI``, shape (..., 2)."""
    base = np.power(-np.asarray(d_over_ei, dtype=complex), 0.25)
    roots = base[..., None] * np.array([1, 1j, -1, -1j])
    order = np.argsort(-roots.imag, axis=-1)[..., :2]
    return np.take_along_axis(roots, order, axis=-1)


def beam_receptance(d: np.ndarray, ei: complex, distance: np.ndarray) -> np.ndarray:
    """Receptance [m/N] of ``EI w'''' + D w = delta(x)`` at ``|distance|``, (nf, nx).

    ``w = (i / 4 EI) sum_(Im k_j > 0) exp(i k_j |x|) / k_j^3`` (residues in the upper half).
    """
    k = beam_roots(np.asarray(d) / ei)  # (nf, 2)
    x = np.abs(np.asarray(distance, dtype=float))
    terms = np.exp(1j * k[:, None, :] * x[None, :, None]) / k[:, None, :] ** 3
    return 1j / (4.0 * ei) * terms.sum(axis=-1)


class EulerWinklerTrack:
    """Euler beam on a viscoelastic Winkler foundation (per length: k [N/m^2], c [N s/m^2])."""

    def __init__(self, ei=EI, mass=MASS, k=5e7, c=5e4):
        self.ei, self.mass, self.k, self.c = ei, mass, k, c

    def dynamic(self, frequency):
        w = 2.0 * np.pi * np.asarray(frequency, dtype=float)
        return self.k + 1j * w * self.c - self.mass * w**2

    def transfer_receptance(self, frequency, x_load, x_response):
        return beam_receptance(self.dynamic(frequency), self.ei, np.asarray(x_response) - x_load)

    def _moving_roots(self, big_w, v):
        """Roots ``kappa_j`` of the moving-frame dispersion polynomial and ``p'(kappa_j)``."""
        coeffs = [
            self.ei,
            0.0,
            -self.mass * v**2,
            2.0 * self.mass * big_w * v - 1j * self.c * v,
            -self.mass * big_w**2 + 1j * self.c * big_w + self.k,
        ]
        roots = np.roots(coeffs)
        return roots, np.polyval(np.polyder(coeffs), roots)

    def moving_receptance(self, frequency, speed):
        """Deflection under a load ``exp(i W t)`` moving at ``speed`` [m/N], per ``W``.

        Moving frame ``xi = x - v t``: ``d/dt -> i (W - v kappa)``, dispersion polynomial
        ``p = EI kappa^4 - m (W - v kappa)^2 + i c (W - v kappa) + k``;
        ``w(0) = (1/2 pi) int dkappa / p = i sum_(Im kappa_j > 0) 1 / p'(kappa_j)``.
        """
        out = []
        for big_w in 2.0 * np.pi * np.atleast_1d(frequency):
            roots, dp = self._moving_roots(big_w, speed)
            out.append(1j * np.sum(1.0 / dp[roots.imag > 0]))
        return np.asarray(out)

    def moving_transfer_receptance(self, frequency, speed, lead):
        """Deflection ``lead`` [m] ahead of a load ``exp(i W t)`` moving at ``speed`` [m/N].

        ``(1/2 pi) int exp(i kappa xi) / p dkappa``: ``i sum_upper exp(i kappa xi) / p'``
        for ``xi > 0``, ``-i sum_lower ...`` for ``xi < 0`` (Jordan's lemma).
        """
        out = []
        for big_w in 2.0 * np.pi * np.atleast_1d(frequency):
            roots, dp = self._moving_roots(big_w, speed)
            terms = np.exp(1j * roots * lead) / dp
            if lead >= 0:
                out.append(1j * np.sum(terms[roots.imag > 0]))
            else:
                out.append(-1j * np.sum(terms[roots.imag < 0]))
        return np.asarray(out)

    def critical_speed(self):
        """``(4 k EI / m^2)^(1/4)`` [m/s], the undamped critical speed (Fryba 1999, §6)."""
        return (4.0 * self.k * self.ei / self.mass**2) ** 0.25


class GradedTrack:
    """A track whose receptance scales with the load position: ``(1 + g x_load) alpha``.

    Not reciprocal (a double, not a physical track): it makes the moving static
    deflection affine in position with slope ``P0 g alpha_mov(0)`` exactly, whatever the
    kernel's length, which tests the family over load positions along a finite slab.
    """

    def __init__(self, base, gradient):
        self.base, self.gradient = base, gradient

    def transfer_receptance(self, frequency, x_load, x_response):
        scale = 1.0 + self.gradient * x_load
        return scale * self.base.transfer_receptance(frequency, x_load, x_response)


class DiscreteSpringTrack:
    """Euler rail on spring-dampers every ``spacing`` [m], ``n_side`` either side of 0."""

    def __init__(self, ei=EI, mass=MASS, spacing=0.6, k=6e7, c=4e4, eta=0.01, n_side=25):
        self.ei = ei * (1.0 + 1j * eta)
        self.mass, self.spacing, self.k, self.c = mass, spacing, k, c
        self.supports = spacing * np.arange(-n_side, n_side + 1)
        self._cache = {}
        self._systems = {}

    def _beam(self, frequency, distance):
        w = 2.0 * np.pi * np.asarray(frequency, dtype=float)
        # a weak foundation (1e-4 of the supports') keeps the free beam finite at 0 Hz
        d = 1e-4 * self.k / self.spacing - self.mass * w**2 + 0j
        return beam_receptance(d, self.ei, distance)

    def _system(self, frequency):
        """The supports' reaction system ``I + A K`` (nf, N, N) and ``K`` (nf,) of a frequency
        grid, built once per grid: ``A`` the beam between supports, a function of
        ``|gap|`` alone, evaluated once per distinct gap (the values it has in the full
        N x N matrix, element by element)."""
        key = frequency.tobytes()
        if key not in self._systems:
            w = 2.0 * np.pi * frequency
            ks = self.k + 1j * w * self.c  # (nf,)
            gap = self.supports[:, None] - self.supports[None, :]
            distinct, index = np.unique(np.abs(gap), return_inverse=True)
            a = self._beam(frequency, distinct)[:, index.reshape(gap.shape)]
            self._systems = {key: (np.eye(gap.shape[0])[None] + a * ks[:, None, None], ks)}
        return self._systems[key]

    def _support_displacement(self, frequency, x_load):
        key = (frequency.size, float(frequency[0]), float(frequency[-1]), float(x_load))
        if key not in self._cache:
            system, ks = self._system(frequency)
            rhs = self._beam(frequency, self.supports - x_load)
            self._cache = {key: (np.linalg.solve(system, rhs[..., None])[..., 0], ks)}
        return self._cache[key]

    def transfer_receptance(self, frequency, x_load, x_response):
        frequency = np.atleast_1d(np.asarray(frequency, dtype=float))
        ws, ks = self._support_displacement(frequency, x_load)
        x_response = np.asarray(x_response, dtype=float)
        direct = self._beam(frequency, x_response - x_load)
        gap = (x_response[:, None] - self.supports[None, :]).ravel()
        g = self._beam(frequency, gap).reshape(frequency.size, x_response.size, -1)
        return direct - np.einsum("fxs,fs->fx", g, ws * ks[:, None])


def _lumped(mass, damping, stiffness, static_load, loss=None):
    mass, damping, stiffness = (
        np.atleast_2d(np.asarray(a, float)) for a in (mass, damping, stiffness)
    )
    loss = np.zeros_like(stiffness) if loss is None else np.atleast_2d(loss)
    return SimpleNamespace(
        mass=mass,
        damping=damping,
        stiffness=stiffness,
        loss_stiffness=loss,
        contact_dofs=np.array([0]),
        static_loads=np.array([float(static_load)]),
    )


class LumpedDouble:
    """A one-wheel lumped vehicle (``VehicleModel`` with ``matrices()``)."""

    def __init__(self, mats):
        self._m = mats
        self.wheel_offsets = np.zeros(1)
        self.static_loads = mats.static_loads

    def matrices(self):
        return self._m

    def receptance_matrix(self, frequency):
        w = 2.0 * np.pi * np.asarray(frequency, dtype=float)[:, None, None]
        m = self._m
        z = m.stiffness + 1j * m.loss_stiffness + 1j * w * m.damping - w**2 * m.mass
        return np.linalg.inv(z)[:, :1, :1]


class TwoMassVehicle:
    """Two independent wheel masses [kg] ``spacing`` [m] apart, each with its load [N]."""

    def __init__(self, mass=600.0, spacing=1.8, static_load=75e3):
        self.mass = mass
        self.wheel_offsets = np.array([0.0, spacing])
        self.static_loads = np.array([static_load, static_load])

    def matrices(self):
        zero = np.zeros((2, 2))
        return SimpleNamespace(
            mass=self.mass * np.eye(2),
            damping=zero,
            stiffness=zero,
            loss_stiffness=zero,
            contact_dofs=np.array([0, 1]),
            static_loads=self.static_loads,
        )

    def receptance_matrix(self, frequency):
        w = 2.0 * np.pi * np.asarray(frequency, dtype=float)
        return -np.eye(2)[None] / (self.mass * w[:, None, None] ** 2)


class BogieVehicle(TwoMassVehicle):
    """Two wheel masses on primary springs to one bogie mass (bounce only), coupled."""

    def __init__(self, mass=600.0, bogie=1500.0, k=2e6, c=4e4, spacing=1.8, static_load=75e3):
        super().__init__(mass, spacing, static_load)
        self.bogie, self.k, self.c = bogie, k, c

    def matrices(self):
        link = np.array([[1.0, 0.0, -1.0], [0.0, 1.0, -1.0]])
        kk = self.k * link.T @ link
        return SimpleNamespace(
            mass=np.diag([self.mass, self.mass, self.bogie]),
            damping=self.c / self.k * kk,
            stiffness=kk,
            loss_stiffness=np.zeros((3, 3)),
            contact_dofs=np.array([0, 1]),
            static_loads=self.static_loads,
        )

    def receptance_matrix(self, frequency):
        m = self.matrices()
        w = 2.0 * np.pi * np.asarray(frequency, dtype=float)[:, None, None]
        z = m.stiffness + 1j * w * m.damping - w**2 * m.mass
        return np.linalg.inv(z)[:, :2, :2]


def mass_vehicle(mass=600.0, static_load=75e3):
    """An unsprung wheel mass [kg] with a constant static load [N]."""
    return LumpedDouble(_lumped([[mass]], [[0.0]], [[0.0]], static_load))


def quarter_bogie_vehicle(m_w=1000.0, m_b=700.0, k=1.2e6, c=1e4, static_load=98e3):
    """Wheelset, primary suspension, free bogie (the wheel-flat study's quarter bogie)."""
    kk = np.array([[k, -k], [-k, k]])
    cc = np.array([[c, -c], [-c, c]])
    return LumpedDouble(_lumped(np.diag([m_w, m_b]), cc, kk, static_load))


def make_scenario(
    speed=20.0,
    duration=0.2,
    sample_rate=20e3,
    contact="linear",
    support="continuous",
    spacing=None,
    roughness=(),
    flat=None,
    contact_constant=9.4e10,
    slab_length=None,
):
    """A Scenario for the doubles (the rail data are used for the kernel distance grid)."""
    rail = Rail(bending_stiffness=EI, mass_per_length=MASS)
    slab = None
    if slab_length is not None:
        slab = SlabPlate(slab_length, 3.0, 0.3, 3e10, 0.2, 2500.0, 0.02, 0.75)
    track = Track(
        model="slab_on_ground" if slab else "ballasted" if support == "discrete" else "rigid_base",
        support=support,
        rail=rail,
        pad=Spring(1e8),
        sleeper_spacing=spacing,
        sleeper=Mass(150.0) if support == "discrete" else None,
        slab_plate=slab,
    )
    vehicle = Vehicle(model="wheelset", wheelset_mass=600.0, wheel_radius=0.46, static_load=75e3)
    td = TimeDomain(
        enabled=True,
        duration=duration,
        sample_rate=sample_rate,
        contact=contact,
        contact_constant=contact_constant,
    )
    return Scenario(
        name="double",
        speed=speed,
        vehicle=vehicle,
        track=track,
        excitation=Excitation(roughness=tuple(roughness), wheel_flat=flat),
        analysis=Analysis(1.0, 2000.0, 1.0, time_domain=td),
    )


def sinusoid(wavelength, amplitude):
    return RoughnessComponent(type="sinusoid", wavelength=wavelength, amplitude=amplitude)


def flat(depth, shape="haversine", first_impact=1.0, length=None):
    return WheelFlat(depth=depth, shape=shape, length=length, first_impact=first_impact)


# ---------------------------------------------------------------------------------------
# checks of the doubles themselves


def test_winkler_static_receptance_closed_form():
    """Static point receptance of a beam on Winkler foundation: ``1/(8 EI beta^3)``,
    ``beta = (k / 4 EI)^(1/4)`` (Hetenyi, Beams on elastic foundation, 1946, §3); the
    residue formula must reproduce it to rounding (1e-10)."""
    track = EulerWinklerTrack(c=0.0)
    beta = (track.k / (4.0 * EI)) ** 0.25
    got = track.transfer_receptance(np.array([0.0]), 0.0, np.array([0.0]))[0, 0]
    assert abs(got - 1.0 / (8.0 * EI * beta**3)) < 1e-10 * abs(got)


def test_winkler_receptance_against_wavenumber_quadrature():
    """Residues against the numerical wavenumber integral (DESIGN §2.2 cross-check) of
    ``(1/pi) int_0^inf cos(k x) / (EI k^4 + D) dk`` at 120 Hz, 1.3 m: within 1e-6 (the
    quadrature's own accuracy)."""
    track = EulerWinklerTrack()
    d = track.dynamic(np.array([120.0]))[0]

    def part(k, fn):
        return fn(EI / (EI * k**4 + d)) / np.pi  # scaled by EI: quad has an absolute tol

    # QUADPACK's Fourier-integral rule (QAWF) for the cos(k x) weight
    re = scipy.integrate.quad(part, 0, np.inf, (np.real,), weight="cos", wvar=1.3)[0] / EI
    im = scipy.integrate.quad(part, 0, np.inf, (np.imag,), weight="cos", wvar=1.3)[0] / EI
    got = track.transfer_receptance(np.array([120.0]), 0.0, np.array([1.3]))[0, 0]
    assert abs(got - (re + 1j * im)) < 1e-6 * abs(got)


def test_moving_receptance_tends_to_stationary():
    """At vanishing speed the moving-frame receptance is the stationary point receptance
    (same dispersion polynomial with v = 0); 1e-9 relative (root-finding rounding)."""
    track = EulerWinklerTrack()
    f = np.array([0.0, 50.0, 400.0])
    got = track.moving_receptance(f, 1e-6)
    want = track.transfer_receptance(f, 0.0, np.array([0.0]))[:, 0]
    np.testing.assert_allclose(got, want, rtol=1e-9)


def test_discrete_track_reciprocity_and_softer_midspan():
    """Reciprocity ``alpha(a, b) = alpha(b, a)`` (Maxwell-Betti) to 1e-8, and the static
    midspan receptance exceeds the receptance over a support (the position dependence
    behind parametric excitation; Grassie et al. 1982)."""
    track = DiscreteSpringTrack(n_side=15)
    f = np.array([0.0, 300.0, 1000.0])
    ab = track.transfer_receptance(f, 0.1, np.array([0.47]))[:, 0]
    ba = track.transfer_receptance(f, 0.47, np.array([0.1]))[:, 0]
    np.testing.assert_allclose(ab, ba, rtol=1e-8)
    over = track.transfer_receptance(f[:1], 0.0, np.array([0.0]))[0, 0]
    mid = track.transfer_receptance(f[:1], 0.3, np.array([0.3]))[0, 0]
    assert mid.real > 1.01 * over.real
