"""End-to-end check of the PSD conventions: roughness PSD -> force PSD -> force variance.

An independent time-domain integration (scipy.signal.lsim of the equations of motion)
of a wheel on its primary suspension, rolling over a realisation of the tram roughness
(``roughness.profile``) on a lumped mass-spring-damper track, must give the contact
force variance that the frequency domain predicts as the integral of ``force_psd``.
"""

from __future__ import annotations

import numpy as np
import pytest

from solver.interaction import frequency_domain
from solver.roughness import profile
from solver.scenario import (
    Analysis,
    Excitation,
    Rail,
    Scenario,
    Spring,
    Suspension,
    TimeDomain,
    Track,
    Vehicle,
)
from solver.vehicle import build_vehicle
from tests.test_interaction_doubles import PointOnlyTrack
from tests.test_roughness import TRAM

M_W, K_1, C_1 = 350.0, 0.4e6, 6.4e3  # wheel [kg], primary [N/m], [N s/m] (tram study)
M_T, K_T, C_T = 150.0, 1.0e8, 6.0e4  # lumped track: mass [kg], stiffness [N/m], [N s/m]
C_H, P0, V = 1.0e11, 44.1e3, 20.0  # Hertz constant [N/m^1.5], static load [N], speed [m/s]


def test_force_variance_of_a_realisation_matches_the_force_psd_integral():
    """Parseval through the coupled system. Equations of motion (CONTRACT §1 signs):
    ``m w'' + c1 w' + k1 w = -F``, ``m_t u'' + c_t u' + k_t u = F``,
    ``F = k_H (w - u + r)``, integrated by lsim (first-order hold) at 20 kHz over two
    periods of a periodic 65.5 m realisation, the first discarded as transient. The
    variance of F over the second period equals the integral of the frequency-domain
    ``force_psd`` (0.05 Hz grid); they agree to 0.4 %. Tolerance 1.5 %: the hold's
    interpolation error at the 20 kHz rate (< 0.3 % at the top of the roughness band)
    and the PSD quadrature.
    """
    from scipy import signal  # here: ~0.5 s of CPU (with scipy.stats) to import

    k_h = 1.5 * C_H ** (2 / 3) * P0 ** (1 / 3)
    a = np.array(
        [
            [0, 1, 0, 0],
            [-(K_1 + k_h) / M_W, -C_1 / M_W, k_h / M_W, 0],
            [0, 0, 0, 1],
            [k_h / M_T, 0, -(K_T + k_h) / M_T, -C_T / M_T],
        ]
    )
    b = np.array([[0], [-k_h / M_W], [0], [k_h / M_T]])
    c = np.array([[k_h, 0, -k_h, 0]])
    d = np.array([[k_h]])
    dt = 1 / 20000.0
    n = 2**16
    x = np.arange(2 * n) * V * dt
    r = profile([TRAM], x[:n], seed=11)
    r = np.concatenate((r, r))  # the realisation is periodic with period n dx
    _, force, _ = signal.lsim((a, b, c, d), r, x / V)
    variance_td = np.var(force[n:])

    vehicle = Vehicle("wheelset", M_W, 0.3, static_load=P0, primary_suspension=Suspension(K_1, C_1))
    track = PointOnlyTrack(
        lambda f: 1 / (K_T + 1j * 2 * np.pi * f * C_T - M_T * (2 * np.pi * f) ** 2)
    )
    scenario = Scenario(
        name="parseval",
        speed=V,
        vehicle=vehicle,
        track=Track("rigid_base", "continuous", Rail(1.0, 1.0), Spring(1.0, per_seat=False)),
        excitation=Excitation(roughness=(TRAM,)),
        analysis=Analysis(0.05, 800.0, 0.05, time_domain=TimeDomain(contact_constant=C_H)),
    )
    fd = frequency_domain(scenario, track, build_vehicle(vehicle))
    variance_fd = np.sum(fd.force_psd) * 0.05
    assert variance_td == pytest.approx(variance_fd, rel=0.015)
