"""Compiled form of :mod:`solver.ground.layered` for the dynamic case (``omega > 0``).

The same wave solution, layer matrices ``K = T D^-1`` (Kausel & Roesset 1981, eq. 22)
and assembly as :func:`solver.ground.layered.flexibility_at_depth`, per wavenumber in one
compiled loop instead of a sequence of array operations (the radial tables of the strip
kernels evaluate it at ~2000 wavenumbers per frequency). For a dynamic P or SV wave
``u_x = A_x E``, ``u_z = A_z E``, ``E = exp(s zeta)``, so the face tractions are
``sigma_xz = mu E (s A_x - i k A_z)`` and ``sigma_zz = E [lambda (-i k A_x + s A_z) +
2 mu s A_z]``. ``tests/test_ground_kernels.py`` checks it against the array form.
"""

from __future__ import annotations

import cmath

import numba
import numpy as np

from solver import compile_lock
from solver.ground.media import ComplexMedium
from solver.ground.small_solve import _solve_one


@numba.njit(cache=True, nogil=True, inline="always")
def _wave(j, k, a, b):  # pragma: no cover - compiled
    """(s, A_x, A_z) of wave j: 0 down P, 1 down SV, 2 up P, 3 up SV."""
    sign = -1.0 if j < 2 else 1.0
    ik = 1j * k
    if j % 2 == 0:
        return sign * a, -ik, sign * a
    return sign * b, -sign * b, -ik


@compile_lock.locked
@numba.njit(cache=True, nogil=True)
def _stack_flexibility(mu, lam, kp, ks, h, k, dof):  # pragma: no cover - compiled
    """Vertical displacement at interface ``dof`` per unit vertical surface traction,
    (nk,) complex. ``mu``, ``lam``, ``kp``, ``ks`` (nmedia,) the layers top first then
    the half-space, ``h`` (nmedia - 1,) the layers' thicknesses [m], ``k`` (nk,) [rad/m]."""
    nl = h.size
    n = 2 * (nl + 1)
    out = np.empty(k.size, dtype=np.complex128)
    big = np.zeros((n, n), dtype=np.complex128)
    rhs = np.zeros((n, 1), dtype=np.complex128)
    d = np.zeros((4, 4), dtype=np.complex128)
    t = np.zeros((4, 4), dtype=np.complex128)
    for q in range(k.size):
        kk = k[q]
        big[:, :] = 0.0
        for i in range(nl + 1):
            a = cmath.sqrt(kk * kk - kp[i] * kp[i])
            b = cmath.sqrt(kk * kk - ks[i] * ks[i])
            m_, l_ = mu[i], lam[i]
            nw = 4 if i < nl else 2
            for j in range(nw):
                s, ax, az = _wave(j, kk, a, b)
                sxz = m_ * (s * ax - 1j * kk * az)
                szz = l_ * (-1j * kk * ax + s * az) + 2.0 * m_ * s * az
                if i < nl:
                    # down waves E = 1 at the top, exp(s h) at the bottom; up waves
                    # exp(-s h) at the top (s > 0: decays upwards), 1 at the bottom
                    if j < 2:
                        e0, e1 = 1.0 + 0j, cmath.exp(s * h[i])
                    else:
                        e0, e1 = cmath.exp(-s * h[i]), 1.0 + 0j
                    # D^T and T^T (rows = waves) for K^T = D^-T T^T
                    d[j, 0], d[j, 1], d[j, 2], d[j, 3] = ax * e0, az * e0, ax * e1, az * e1
                    t[j, 0], t[j, 1] = -sxz * e0, -szz * e0
                    t[j, 2], t[j, 3] = sxz * e1, szz * e1
                else:
                    d[j, 0], d[j, 1] = ax, az
                    t[j, 0], t[j, 1] = -sxz, -szz
            if i < nl:
                _solve_one(d, t)  # t <- K^T
                for r in range(4):
                    for c in range(4):
                        big[2 * i + r, 2 * i + c] += t[c, r]
            else:
                dd = d[:2, :2].copy()
                tt = t[:2, :2].copy()
                _solve_one(dd, tt)
                for r in range(2):
                    for c in range(2):
                        big[n - 2 + r, n - 2 + c] += tt[c, r]
        rhs[:, 0] = 0.0
        rhs[1, 0] = 1.0
        _solve_one(big, rhs)
        out[q] = rhs[2 * dof + 1, 0]
    return out


def stack_flexibility(
    stack: list[ComplexMedium], halfspace: ComplexMedium, omega: float, k: np.ndarray, index: int
) -> np.ndarray:
    """``u_z`` at interface ``index`` (0 the surface) per unit vertical surface traction
    [m/Pa] of the layers ``stack`` on ``halfspace`` at ``omega`` [rad/s] > 0, ``k`` [rad/m]
    (any shape)."""
    media = [*stack, halfspace]
    mu = np.array([m.shear_modulus for m in media], dtype=complex)
    lam = np.array([m.lame_lambda for m in media], dtype=complex)
    kp = np.array([m.wavenumbers(omega)[0] for m in media], dtype=complex)
    ks = np.array([m.wavenumbers(omega)[1] for m in media], dtype=complex)
    h = np.array([float(m.thickness) for m in stack], dtype=float)
    k = np.asarray(k, dtype=float)
    return _stack_flexibility(mu, lam, kp, ks, h, np.ascontiguousarray(k.ravel()), index).reshape(
        k.shape
    )
