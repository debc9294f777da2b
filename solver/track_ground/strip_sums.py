"""Compiled ky sums of the strip flexibility (:mod:`solver.track_ground.strip`).

``G(kx_i, y_m) ~ sum_j [N(k_ij) - C / sqrt(k_ij^2 + kappa^2)] W_jm`` with
``k_ij = sqrt(kx_i^2 + ky_j^2)`` and ``N`` linearly interpolated in ``k N(k)`` from a
radial table (exact for the static ``C / k`` kernel; the static kernel beyond the
table's end), as :class:`solver.track_ground.strip.RadialKernel` does. The sums are
fused loops: the (nkx, nky) integrand is never stored, and for each kx the table
position walks forward with ky (the ky nodes of a row ascend) from a binary search for
the row's first node, so the interpolation costs O(1) per node (a walk from the
table's start cost O(n_table) per row: ~1700 steps for each of ~1400 receiver rows at
100 Hz, as many as the row's nodes).

In :func:`common_sums` a row's ``k``, ``1 / k`` and ``1 / sqrt(k^2 + kappa^2)`` are
computed first in a loop of their own (no table walk in it: compiled to SIMD square
roots and divisions), and the sums of one offset (the centre line, ``ny = 1``) are kept
in scalars, not in an array the loop reads back each node. The compiled code is built
with ``error_model="numpy"``: no zero-division checks in the loops (no division there
is by zero: ``k >= k_table[0] > 0``, ``k^2 + kappa^2 > 0``).
"""

from __future__ import annotations

import numba
import numpy as np

from solver import compile_lock


@numba.njit(cache=True, nogil=True, fastmath=True, error_model="numpy")
def _segments(k_tab, kn_tab):  # pragma: no cover - compiled
    """Per table segment p, one row (a node reads one cache line): real and imaginary
    parts of ``k N`` at its start and of its slope, (n_table - 1, 4)."""
    n_tab = k_tab.size
    seg = np.empty((n_tab - 1, 4))
    for p in range(n_tab - 1):
        s = (kn_tab[p + 1] - kn_tab[p]) / (k_tab[p + 1] - k_tab[p])
        seg[p, 0] = kn_tab[p].real
        seg[p, 1] = kn_tab[p].imag
        seg[p, 2] = s.real
        seg[p, 3] = s.imag
    return seg


@numba.njit(cache=True, nogil=True, inline="always", fastmath=True, error_model="numpy")
def _interpolated(kk, inv, inv_ref, k_tab, seg, cr, ci, p):  # pragma: no cover - compiled
    """Real and imaginary parts of ``N(k) - C / sqrt(k^2 + kappa^2)`` at ``kk = max(k,
    k_table[0])`` given ``inv = 1 / kk`` and ``inv_ref = 1 / sqrt(k^2 + kappa^2)``, and the
    table position (walked forward from ``p``); ``seg`` of :func:`_segments`."""
    n_tab = k_tab.size
    if kk > k_tab[n_tab - 1]:
        nr = cr * inv
        ni = ci * inv
    else:
        while p < n_tab - 2 and k_tab[p + 1] < kk:
            p += 1
        d = kk - k_tab[p]
        nr = (seg[p, 0] + d * seg[p, 2]) * inv
        ni = (seg[p, 1] + d * seg[p, 3]) * inv
    return nr - cr * inv_ref, ni - ci * inv_ref, p


@numba.njit(cache=True, nogil=True, inline="always", fastmath=True, error_model="numpy")
def _remainder(q2, k_tab, seg, cr, ci, kap2, p):  # pragma: no cover - compiled
    """Real and imaginary parts of ``N(k) - C / sqrt(k^2 + kappa^2)`` at ``k^2 = q2``, and
    the table position (walked forward from ``p``)."""
    kk = max(np.sqrt(q2), k_tab[0])
    return _interpolated(kk, 1.0 / kk, 1.0 / np.sqrt(q2 + kap2), k_tab, seg, cr, ci, p)


@numba.njit(cache=True, nogil=True, fastmath=True, error_model="numpy")
def _row_scales(x2, ky, k0, kap2, kk, inv, inv_ref):  # pragma: no cover - compiled
    """``kk = max(sqrt(x2 + ky^2), k0)``, ``inv = 1 / kk`` and ``inv_ref = 1 /
    sqrt(x2 + ky^2 + kap2)`` of one row, into the given arrays (a loop without the
    table walk: SIMD)."""
    for j in range(ky.size):
        q2 = x2 + ky[j] * ky[j]
        k = max(np.sqrt(q2), k0)
        kk[j] = k
        inv[j] = 1.0 / k
        inv_ref[j] = 1.0 / np.sqrt(q2 + kap2)


@numba.njit(cache=True, nogil=True, inline="always")
def _start(k_tab, q2):  # pragma: no cover - compiled
    """The table segment where a row's walk starts: the last ``p <= n - 2`` with
    ``k_tab[p + 1] < sqrt(q2)`` or 0 (binary search; the walk of :func:`_remainder`
    would reach the same ``p`` from 0)."""
    k = np.sqrt(q2)
    lo, hi = 0, k_tab.size - 2
    if k_tab[1] >= k:
        return 0
    # invariant: k_tab[lo + 1] < k, and k_tab[hi + 1] >= k unless hi = n - 2
    while lo < hi:
        mid = (lo + hi + 1) // 2
        if k_tab[mid + 1] < k:
            lo = mid
        else:
            hi = mid - 1
    return min(lo + 1, k_tab.size - 2)


@compile_lock.locked
@numba.njit(cache=True, nogil=True, fastmath=True, error_model="numpy")
def common_sums(kx2, ky, weight, k_tab, kn_tab, c_static, kap2):  # pragma: no cover
    """``sum_j R(kx_i^2 + ky_j^2) weight[j, m]``, (nkx, ny) complex.

    ``kx2`` (nkx,) [rad^2/m^2], ``ky`` (nky,) ascending [rad/m], ``weight`` (nky, ny)
    real, the weights of ``cos(ky y_m)`` times ``sinc(ky b)``,
    ``k_tab`` ascending and ``kn_tab = k N(k)`` the radial table, ``c_static`` C [1/Pa]
    (0: no reference kernel, and N = 0 beyond the table), ``kap2`` kappa^2 [rad^2/m^2].
    """
    nkx, nky, ny = kx2.size, ky.size, weight.shape[1]
    seg = _segments(k_tab, kn_tab)
    cr, ci = c_static.real, c_static.imag
    out = np.zeros((nkx, ny), dtype=np.complex128)
    acc_r = np.zeros(ny)
    acc_i = np.zeros(ny)
    kk = np.empty(nky)
    inv = np.empty(nky)
    inv_ref = np.empty(nky)
    for i in range(nkx):
        _row_scales(kx2[i], ky, k_tab[0], kap2, kk, inv, inv_ref)
        p = _start(k_tab, kx2[i] + ky[0] * ky[0]) if nky else 0
        if ny == 1:
            s_r = 0.0
            s_i = 0.0
            for j in range(nky):
                rr, ri, p = _interpolated(kk[j], inv[j], inv_ref[j], k_tab, seg, cr, ci, p)
                s_r += rr * weight[j, 0]
                s_i += ri * weight[j, 0]
            out[i, 0] = s_r + 1j * s_i
            continue
        acc_r[:] = 0.0
        acc_i[:] = 0.0
        for j in range(nky):
            rr, ri, p = _interpolated(kk[j], inv[j], inv_ref[j], k_tab, seg, cr, ci, p)
            for m in range(ny):
                w = weight[j, m]
                acc_r[m] += rr * w
                acc_i[m] += ri * w
        for m in range(ny):
            out[i, m] = acc_r[m] + 1j * acc_i[m]
    return out


@compile_lock.locked
@numba.njit(cache=True, nogil=True, fastmath=True, error_model="numpy")
def row_sums(kx2, ky, weight, y, k_tab, kn_tab, c_static, kap2):  # pragma: no cover
    """As :func:`common_sums` with ky nodes and weights of their own per kx row:
    ``ky``, ``weight`` (nkx, nky) real (each row ascending), ``y`` (ny,) [m]."""
    nkx, nky, ny = kx2.size, ky.shape[1], y.size
    seg = _segments(k_tab, kn_tab)
    cr, ci = c_static.real, c_static.imag
    out = np.zeros((nkx, ny), dtype=np.complex128)
    for i in range(nkx):
        p = _start(k_tab, kx2[i] + ky[i, 0] * ky[i, 0]) if nky else 0
        for j in range(nky):
            q = ky[i, j]
            rr, ri, p = _remainder(kx2[i] + q * q, k_tab, seg, cr, ci, kap2, p)
            w = weight[i, j]
            rr *= w
            ri *= w
            for m in range(ny):
                c = np.cos(q * y[m])
                out[i, m] += (rr * c) + 1j * (ri * c)
    return out
