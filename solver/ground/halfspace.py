"""Homogeneous elastic half-space under a vertical surface traction, wavenumber domain.

With ``exp(+i w t)`` and z positive downwards, a vertical surface traction
``sigma_z(k_x, k_y)`` (positive pushing down) gives the surface vertical displacement
``u_z = N(k) sigma_z`` with ``k = |(k_x, k_y)|`` and

    N(k) = -k_s^2 a / (mu F(k)),   F(k) = (2 k^2 - k_s^2)^2 - 4 k^2 a b,
    a = sqrt(k^2 - k_p^2),  b = sqrt(k^2 - k_s^2),  Re a, Re b > 0,

the Rayleigh denominator F of Lamb (1904). ``N`` has units m/Pa (m^3/N for the 2D
transform). References: Lamb (1904), Phil. Trans. R. Soc. A 203, 1-42; Graff (1975),
Wave Motion in Elastic Solids, sec. 6.4; Sheng, Jones & Petyt (1999), J. Sound Vib.
225(1), 3-28, eq. 7-12 (the same kernel from the layer matrices).
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import brentq

from solver.ground.media import ComplexMedium


def rayleigh_denominator(k: np.ndarray, k_p: complex, k_s: complex) -> np.ndarray:
    """``F(k) = (2k^2 - k_s^2)^2 - 4 k^2 a b`` [rad^4/m^4]; ``k``, ``k_p``, ``k_s`` [rad/m]."""
    k = np.asarray(k)
    a = np.sqrt(k * k - k_p * k_p)
    b = np.sqrt(k * k - k_s * k_s)
    return (2.0 * k * k - k_s * k_s) ** 2 - 4.0 * k * k * a * b  # Lamb (1904); Graff eq. 6.4.19


def _denominator(kk: np.ndarray, a: np.ndarray, b: np.ndarray, k_s: complex) -> np.ndarray:
    """:func:`rayleigh_denominator` from ``kk = k * k``, ``a`` and ``b`` already formed by
    the caller (the kernels need ``a`` and ``b`` themselves): the same operations on the
    same values, so bitwise its result (``2 k k`` and ``4 k k`` are exact multiples of
    ``k k``), one square root and three products per point fewer."""
    return (2.0 * kk - k_s * k_s) ** 2 - 4.0 * kk * a * b


def surface_flexibility(medium: ComplexMedium, omega: float, k: np.ndarray) -> np.ndarray:
    """Surface vertical displacement per vertical traction, ``N(k, w)`` [m/Pa].

    ``omega`` [rad/s] (0 gives the static kernel ``(1 - nu*) / (mu* k)`` exactly),
    ``k`` radial wavenumbers [rad/m], any shape, k > 0. Returns complex, shape of ``k``.
    """
    k = np.asarray(k, dtype=float)
    if omega == 0.0:
        return medium.static_flexibility_factor() / k  # Boussinesq (1885), transformed
    k_p, k_s = medium.wavenumbers(omega)
    kk = k * k
    a = np.sqrt(kk - k_p * k_p)
    f = _denominator(kk, a, np.sqrt(kk - k_s * k_s), k_s)  # Graff eq. 6.4.19
    return -(k_s * k_s) * a / (medium.shear_modulus * f)  # Graff (1975) eq. 6.4.20


def depth_flexibility(
    medium: ComplexMedium, omega: float, k: np.ndarray, depth: float
) -> np.ndarray:
    """Vertical displacement at ``depth`` z [m] per vertical surface traction [m/Pa].

    The down-going P and SV potentials ``A e^{-a z}``, ``B e^{-b z}`` of Lamb's problem
    with a shear-free surface (``B = 2 i k a A / (2k^2 - k_s^2)``) give
    ``N_z = a [(2k^2 - k_s^2) e^{-a z} - 2 k^2 e^{-b z}] / (mu F)``, which is
    :func:`surface_flexibility` at z = 0 (Graff 1975, sec. 6.4; Lamb 1904). At
    ``omega`` 0 it is Boussinesq's ``[2 (1 - nu) + k z] e^{-k z} / (2 mu k)`` (the Hankel
    transform of ``[2 (1 - nu) + z^2 / R^2] / (4 pi mu R)``; Johnson 1985, Contact
    Mechanics, eq. 3.22). ``omega`` [rad/s], ``k`` [rad/m] > 0 (any shape).
    """
    k = np.asarray(k, dtype=float)
    z = float(depth)
    mu = medium.shear_modulus
    if omega == 0.0:
        nu = medium.poisson_ratio
        return (2.0 * (1.0 - nu) + k * z) * np.exp(-k * z) / (2.0 * mu * k)
    k_p, k_s = medium.wavenumbers(omega)
    kk = k * k
    a = np.sqrt(kk - k_p * k_p)
    b = np.sqrt(kk - k_s * k_s)
    f = _denominator(kk, a, b, k_s)  # Graff eq. 6.4.19
    # (2k^2 - k_s^2) e^{-az} - 2k^2 e^{-bz} without the cancellation of its two terms at
    # k >> k_s: e^{-az} - e^{-bz} = e^{-bz} expm1(-(a - b) z), a - b = (k_s^2 - k_p^2) / (a + b)
    a_minus_b = (k_s * k_s - k_p * k_p) / (a + b)
    top = 2.0 * kk * np.exp(-b * z) * np.expm1(-a_minus_b * z) - k_s * k_s * np.exp(-a * z)
    return a * top / (mu * f)


def rayleigh_speed_ratio(poisson_ratio: float) -> float:
    """c_R / c_s of an undamped half-space, the real root of Rayleigh's equation [-].

    ``(2 - x)^2 = 4 sqrt(1 - x) sqrt(1 - x q)`` with ``x = (c_R/c_s)^2`` and
    ``q = (c_s/c_p)^2`` (Graff 1975, eq. 6.3.12), bracketed in (0, 1).
    """
    q = (1.0 - 2.0 * poisson_ratio) / (2.0 * (1.0 - poisson_ratio))

    def g(x: float) -> float:
        return (2.0 - x) ** 2 - 4.0 * np.sqrt(1.0 - x) * np.sqrt(1.0 - x * q)

    return float(np.sqrt(brentq(g, 1e-6, 1.0 - 1e-12, xtol=1e-15)))


def rayleigh_wavenumber(medium: ComplexMedium, omega: float) -> complex:
    """Complex Rayleigh wave number k_R [rad/m] at ``omega`` [rad/s] > 0.

    Newton iteration on ``F(k) = 0`` from the undamped root; Im k_R < 0 for a damped medium.
    """
    k_p, k_s = medium.wavenumbers(omega)
    nu_real = float(np.real(medium.poisson_ratio))
    k = k_s / rayleigh_speed_ratio(nu_real)
    for _ in range(50):
        step = rayleigh_denominator(k, k_p, k_s) / _rayleigh_derivative(k, k_p, k_s)
        k = k - step
        if abs(step) < 1e-14 * abs(k):
            break
    return complex(k)


def _rayleigh_derivative(k: complex, k_p: complex, k_s: complex) -> complex:
    """dF/dk [rad^3/m^3]."""
    a = np.sqrt(k * k - k_p * k_p)
    b = np.sqrt(k * k - k_s * k_s)
    return 8.0 * k * (2.0 * k * k - k_s * k_s) - 8.0 * k * a * b - 4.0 * k**3 * (b / a + a / b)


def rayleigh_far_field(medium: ComplexMedium, omega: float, r: np.ndarray) -> np.ndarray:
    """Rayleigh-wave (pole) part of the surface Green's function G_zz(r) [m/N].

    Writing ``G = (1/2pi) int N(k) J0(kr) k dk = (1/4pi) int_-inf^inf N H0^(2)(kr) k dk`` and
    closing below the real axis picks up ``-2 pi i`` times the residue at k_R:
    ``G_R = (i/2) k_R k_s^2 a_R H0^(2)(k_R r) / (mu F'(k_R))`` (Lamb 1904; Miller & Pursey
    1954, Proc. R. Soc. A 223, eq. 37 for the undamped case). It is the whole field
    for ``k_R r >> 1`` up to body-wave terms of relative order ``(k_R r)^-1.5``.
    ``omega`` [rad/s] > 0, ``r`` [m] > 0.
    """
    from scipy.special import hankel2

    r = np.asarray(r, dtype=float)
    k_p, k_s = medium.wavenumbers(omega)
    k_r = rayleigh_wavenumber(medium, omega)
    a_r = np.sqrt(k_r * k_r - k_p * k_p)
    residue_factor = k_s * k_s * a_r / (medium.shear_modulus * _rayleigh_derivative(k_r, k_p, k_s))
    return 0.5j * k_r * residue_factor * hankel2(0, k_r * r)
