"""The time-stepping of wheel/rail interaction: a compiled fast loop and a direct reference.

At each step ``n`` the rail displacement under wheel ``i`` is the static part (the
moving static loads, :func:`static_rail_displacement`), plus the convolution of the
moving Green's function kernels with the past dynamic contact forces, plus the
current-step term; the wheel displacement is the vehicle's free step plus its
current-step compliance (:mod:`solver.time_domain.vehicle_step`). The contact
compression ``delta = w_wheel - w_rail + r`` (CONTRACT §1) then leaves one scalar
equation per wheel, ``delta = a - c F`` with the Hertz law ``F = C_H delta^1.5`` for
``delta > 0`` and ``F = 0`` otherwise (DESIGN §2.5), solved on
``G(delta) = delta + c C_H delta^1.5 - a'`` (``G`` increasing for ``c > 0``), in
``s = sqrt(delta)`` by Halley's method (:func:`_solve_contact`: no safeguard needed).
Several wheels couple through the track's moving transfer kernels and the vehicle;
their current-step coupling is small, and is resolved by Gauss-Seidel sweeps over the
scalar equations.

Cost: the direct reference sums the whole kernel each step, O(N L). The fast loop
(uniformly partitioned overlap-save convolution, e.g. Wefers, Partitioned convolution
algorithms for real-time auralization, 2015, ch. 5) takes the history older than the
current block of ``B`` steps by FFT, once per block (a compiled frequency-domain delay
line, one forward and one inverse FFT per block), and adds the current block's own
forces directly, pushing each solved force forward over the rest of the block:
O(N (B + P L / B + P log B)) per wheel pair, linear in N for a given kernel. The
kernel family over load positions (sleeper bay, slab) is P convolutions of the force
split between the two nearest positions (linear interpolation in position).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import NamedTuple

import numba
import numpy as np
from numba.core import types
from numba.extending import overload

from solver import compile_lock
from solver.contact_norm.stepping import norm_contact
from solver.time_domain.block_fft import (
    LANES,
    FftPlan,
    LanesPlan,
    fft_plan,
    irfft_rows,
    irfft_second_half,
    lanes_plan,
    rfft_padded,
    rfft_padded_rows,
)

HERTZ = 0
LINEAR = 1
NORM = 2  # Kalker's NORM on a grid (solver.contact_norm.stepping.norm_contact)


@dataclass
class Problem:
    """Everything a run needs, as arrays (SI units).

    ``taps`` (nw, nw, P, L) [m/N] kernels; ``p1, p2`` (nw, N) int phase indices and
    ``w1, w2`` (nw, N) weights of each wheel's load position at each step; ``stat``
    (nw, N) [m] static rail displacement; ``wheel_rest`` (nw,) [m] wheel position at
    rest; ``roughness`` (nw, N) [m]; ``phi, g01, g1`` vehicle step matrices (with
    ``g01 = Gamma0 - Gamma1``), ``contact_dofs`` (nw,), ``wheel_compliance`` (nw, nw)
    [m/N]; ``contact`` HERTZ or LINEAR, ``hertz_constant`` [N/m^1.5], ``linear_stiffness``
    [N/m], ``static_loads`` (nw,) [N], ``delta0`` (nw,) [m] static compression.
    """

    taps: np.ndarray
    p1: np.ndarray
    p2: np.ndarray
    w1: np.ndarray
    w2: np.ndarray
    stat: np.ndarray
    wheel_rest: np.ndarray
    roughness: np.ndarray
    phi: np.ndarray
    g01: np.ndarray
    g1: np.ndarray
    contact_dofs: np.ndarray
    wheel_compliance: np.ndarray
    contact: int
    hertz_constant: float
    linear_stiffness: float
    static_loads: np.ndarray
    delta0: np.ndarray
    #: the NORM contact law's arrays (``NormState.as_tuple()``) when ``contact`` is NORM,
    #: else None (then no NORM code is compiled: :func:`_contact_force`)
    norm: tuple | None = None

    @property
    def n_steps(self) -> int:
        return self.roughness.shape[1]

    @property
    def n_wheels(self) -> int:
        return self.roughness.shape[0]


@dataclass
class Histories:
    """Dynamic contact force [N] (total minus static), wheel and rail displacement [m]."""

    force: np.ndarray
    wheel: np.ndarray
    rail: np.ndarray
    newton_failures: int = 0


class Kernels(NamedTuple):
    """The moving Green's functions: ``taps`` (nw, nw, P, L) [m/N] and, per wheel and step,
    the two kernel positions ``p1``, ``p2`` bracketing the wheel and their weights
    ``w1``, ``w2`` (nw, N)."""

    taps: np.ndarray
    p1: np.ndarray
    p2: np.ndarray
    w1: np.ndarray
    w2: np.ndarray


class Excitation(NamedTuple):
    """Per wheel and step: ``stat`` the rail's static displacement [m], ``roughness`` [m];
    ``wheel_rest`` the wheels' static displacement [m] (nw,)."""

    stat: np.ndarray
    wheel_rest: np.ndarray
    roughness: np.ndarray


class VehicleSteps(NamedTuple):
    """The exact vehicle step ``z' = phi z + g01 F_prev + g1 F``, the matrices transposed
    (``phi_t = phi^T`` (ns, ns), ``g01_t``, ``g1_t`` (nw, ns): the products run down
    contiguous columns, every state component at once), and the vehicle DOF of each
    contact (``cdofs``)."""

    phi_t: np.ndarray
    g01_t: np.ndarray
    g1_t: np.ndarray
    cdofs: np.ndarray


class ContactLaw(NamedTuple):
    """``cw`` the wheels' current-step compliance (nw, nw) [m/N]; ``contact`` HERTZ,
    LINEAR or NORM; Hertz constant ``c_h`` [N/m^1.5], linear stiffness ``k_lin`` [N/m],
    static loads ``p0`` [N] and compressions ``delta0`` [m] (nw,); ``norm`` the NORM grid
    state (solver.contact_norm.stepping), None for Hertz or linear."""

    cw: np.ndarray
    contact: int
    c_h: float
    k_lin: float
    p0: np.ndarray
    delta0: np.ndarray
    norm: tuple | None


class State(NamedTuple):
    """Carried and filled in place: vehicle state ``z``, last dynamic forces ``u_prev``;
    ``force``, ``wheel``, ``rail`` (nw, N) and the force split ``u1 = w1 F``,
    ``u2 = w2 F`` over the two kernel positions; ``roots`` (3, nw) the Hertz roots
    ``sqrt(delta)`` [m^0.5] of the last three steps (0: no contact, or not Hertz)."""

    z: np.ndarray
    u_prev: np.ndarray
    force: np.ndarray
    wheel: np.ndarray
    rail: np.ndarray
    u1: np.ndarray
    u2: np.ndarray
    roots: np.ndarray


class Block(NamedTuple):
    """The block of steps ``n0 <= n < n1`` (kernel sum over ``k >= window_start``),
    ``hist`` (nw, n1 - n0) the rail displacement from forces before the window; with
    ``scatter``, ``u_block`` and ``ahead`` as :func:`run_steps` says."""

    n0: int
    n1: int
    window_start: int
    hist: np.ndarray
    scatter: bool
    u_block: np.ndarray
    ahead: np.ndarray


@numba.njit(cache=True, nogil=True)
def _solve_contact(a, c, p0, contact, c_h, k_lin, delta0, guess):
    """Dynamic force [N] for ``delta = a - c F_dyn``, Hertz or linear, a failure flag
    and the Hertz root ``s = sqrt(delta)`` [m^0.5] (0 without contact, or linear).

    Hertz: Halley's method on ``g(s) = s^2 + c C_H s^3 - target`` in ``s = sqrt(delta)``
    (the module docstring's ``G`` with ``delta = s^2``: increasing and convex for
    ``s > 0``; no square root or power per iteration), ``s -= 2 g g1 / (2 g1^2 - g g2)``
    (``g1``, ``g2``, ``g3 = 6 c C_H`` the derivatives), from ``guess`` [m^0.5] (the
    caller's extrapolation of the last steps' roots) when it is positive and ``guess^2``
    within a factor 4 of ``target``, else from ``s = sqrt(target)`` (right of the root).
    The denominator is positive for ``s > 0`` (``g g2 <= (s^2 + c C_H s^3)(2 + 6 c C_H s)
    < 2 g1^2``), and far right of the root a step takes ``s`` to between a third and a
    half of itself, never below zero. Convergence is cubic, ``e' = K e^3`` with
    ``K = (g2 / (2 g1))^2 - g3 / (6 g1)`` and ``|K| <= 1 / s^2`` (``g2 / (2 g1) =
    (1 + 3 c C_H s) / (s (2 + 3 c C_H s)) <= 1 / s``, ``0 <= g3 / (6 g1) <= 1 / (3 s^2)``);
    with ``e ~ ds`` once converging, the change of ``delta = s^2`` still to come,
    ``~2 s e'``, is at most ``~2 |ds|^3 / s``: it stops when that is below
    ``1e-15 target + 1e-18`` m (one iteration in most steps from the extrapolated guess;
    Newton, stopping on the change of its last step, took three).
    """
    if contact == 1:
        return k_lin * (a - delta0) / (1.0 + k_lin * c), 0, 0.0
    target = a + c * p0
    if target <= 0.0:
        return -p0, 0, 0.0  # loss of contact: F = 0
    guess2 = guess * guess
    s = guess if guess > 0.0 and 0.25 * target < guess2 < 4.0 * target else np.sqrt(target)
    cc = c * c_h
    tol = 1e-15 * target + 1e-18
    for _ in range(60):
        s2 = s * s
        g = s2 + cc * s2 * s - target
        g1 = 2.0 * s + 3.0 * cc * s2
        step = 2.0 * g * g1 / (2.0 * g1 * g1 - g * (2.0 + 6.0 * cc * s))
        s -= step
        if 2.0 * abs(step) * step * step <= tol * s:
            return c_h * s * s * s - p0, 0, s
    return c_h * s * s * s - p0, 1, s


def _contact_force(norm, i, n, a, c, p0, contact, c_h, k_lin, delta0, guess):
    """Dynamic force [N] of wheel ``i`` at step ``n`` for ``delta = a - c F_dyn``, a
    failure flag and the Hertz root (:func:`_solve_contact`; 0 on NORM's grid): NORM's
    contact grid (``norm`` its state tuple; the law gives the total force) or, with
    ``norm`` None, Hertz or linear from the root's ``guess``.

    The law is chosen by ``norm``'s type when :func:`run_steps` is compiled (the
    overload below), not at run time: a Hertz or linear run compiles no NORM code
    (its kernels, ~5.5 s of CPU cold, and their machine code again inside every
    caller)."""
    if norm is None:
        return _solve_contact(a, c, p0, contact, c_h, k_lin, delta0, guess)
    fi, fail = norm_contact(norm, i, n, a + c * p0, c)
    return fi - p0, fail, 0.0


@overload(_contact_force, jit_options={"nogil": True})
def _contact_force_compiled(norm, i, n, a, c, p0, contact, c_h, k_lin, delta0, guess):
    if isinstance(norm, types.NoneType):

        def hertz_or_linear(norm, i, n, a, c, p0, contact, c_h, k_lin, delta0, guess):
            return _solve_contact(a, c, p0, contact, c_h, k_lin, delta0, guess)

        return hertz_or_linear

    def on_grid(norm, i, n, a, c, p0, contact, c_h, k_lin, delta0, guess):
        fi, fail = norm_contact(norm, i, n, a + c * p0, c)
        return fi - p0, fail, 0.0

    return on_grid


@numba.njit(cache=True, nogil=True, inline="always")
def _predict(phi_t, g01_t, z, u_prev, zpred):  # pragma: no cover - compiled
    """The vehicle's state predicted from the last step, ``zpred = phi z + (g0 - g1) u``
    (the exact discretisation of :mod:`solver.time_domain.vehicle_step`), column by
    column: each component's terms in the order of the row sum ``sum_s phi[r, s] z[s]
    + sum_j g01[r, j] u[j]``, all components together (no chain of dependent adds)."""
    ns, nw = z.shape[0], u_prev.shape[0]
    zpred[:] = 0.0
    for s in range(ns):
        zs, col = z[s], phi_t[s]
        for r in range(ns):
            zpred[r] += col[r] * zs
    for j in range(nw):
        uj, col = u_prev[j], g01_t[j]
        for r in range(ns):
            zpred[r] += col[r] * uj


@numba.njit(cache=True, nogil=True, inline="always")
def _advance(zpred, g1_t, f, z):  # pragma: no cover - compiled
    """The vehicle's state at the end of the step, ``z = zpred + g1 f`` (the solved
    contact forces ``f`` [N] enter through ``g1``), column by column."""
    ns = z.shape[0]
    for r in range(ns):
        z[r] = zpred[r]
    for j in range(f.shape[0]):
        fj, col = f[j], g1_t[j]
        for r in range(ns):
            z[r] += col[r] * fj


@numba.njit(cache=True, nogil=True, inline="always")
def _push(ahead, taps, u1, u2, p1, p2, n, base, last):  # pragma: no cover - compiled
    """Step ``n``'s forces pushed into the next ``last`` steps of the window: ``ahead``
    [m] at ``base + 1 ..`` gets each wheel pair's kernel times the two position shares.
    With one kernel position (a continuous track) :func:`_push_single`."""
    nw = u1.shape[0]
    if taps.shape[2] == 1:
        _push_single(ahead, taps, u1, u2, n, base, last)
        return
    for i in range(nw):
        out = ahead[i, base + 1 : base + 1 + last]
        for j in range(nw):
            a1, a2 = u1[j, n], u2[j, n]
            row1 = taps[i, j, p1[j, n], 1 : 1 + last]
            row2 = taps[i, j, p2[j, n], 1 : 1 + last]
            for m in range(last):
                out[m] += a1 * row1[m] + a2 * row2[m]


@numba.njit(cache=True, nogil=True)
def _push_single(ahead, taps, u1, u2, n, base, last):  # pragma: no cover - compiled
    """:func:`_push` with one kernel position (the two shares on the same kernel), up to
    four loading wheels to a pass over the window (:func:`_push_four`). Not inlined: the
    several kernel positions' loop of the caller keeps its own machine code."""
    nw = u1.shape[0]
    for i in range(nw):
        out = ahead[i, base + 1 : base + 1 + last]
        for j in range(0, nw - nw % 4, 4):
            _push_four(out, taps[i], u1, u2, j, n, last)
        for j in range(nw - nw % 4, nw):
            a, row = u1[j, n] + u2[j, n], taps[i, j, 0, 1 : 1 + last]
            for m in range(last):
                out[m] += a * row[m]


@numba.njit(cache=True, nogil=True, inline="always")
def _push_four(out, taps_i, u1, u2, j, n, last):  # pragma: no cover - compiled
    """``out`` [m] += the single-position kernels ``taps_i[j .. j + 3, 0]`` times the
    forces of loading wheels ``j .. j + 3`` at step ``n``, in one loop (the loads and
    stores of ``out`` and the loop's overhead shared by the four)."""
    a0, a1 = u1[j, n] + u2[j, n], u1[j + 1, n] + u2[j + 1, n]
    a2, a3 = u1[j + 2, n] + u2[j + 2, n], u1[j + 3, n] + u2[j + 3, n]
    r0, r1 = taps_i[j, 0, 1 : 1 + last], taps_i[j + 1, 0, 1 : 1 + last]
    r2, r3 = taps_i[j + 2, 0, 1 : 1 + last], taps_i[j + 3, 0, 1 : 1 + last]
    for m in range(last):
        out[m] += a0 * r0[m] + a1 * r1[m] + a2 * r2[m] + a3 * r3[m]


#: steps pushed together into the window (:func:`_push_group`)
GROUP = 4


@numba.njit(cache=True, nogil=True)
def _push_group(ahead, taps, u1, u2, p1, p2, g0, n, n0, n1):  # pragma: no cover - compiled
    """Steps ``g0 .. n`` pushed into the window's steps after ``n`` (``ahead`` [m] at
    ``n + 1 - n0 ..``): each wheel pair's kernel rows of the two positions of each step,
    shifted by the step's lag. A group of :data:`GROUP` steps is added in one loop over
    the window (its loads, stores and overhead shared by the eight rows); a shorter
    group (the block's end), or a kernel shorter than the window, step by step."""
    last = n1 - 1 - n
    n_taps = taps.shape[3]
    if last <= 0:
        return
    nw = u1.shape[0]
    full = n + 1 - g0 == GROUP and n_taps - 1 - (n - g0) >= last
    for i in range(nw):
        out = ahead[i, n + 1 - n0 : n1 - n0]
        for j in range(nw):
            if full:
                _push_four_steps(out, taps[i, j], u1[j], u2[j], p1[j], p2[j], g0, n, last)
                continue
            for k in range(g0, n + 1):
                count = min(last, n_taps - 1 - (n - k))
                if count <= 0:
                    continue
                a1, a2 = u1[j, k], u2[j, k]
                row1 = taps[i, j, p1[j, k], n + 1 - k : n + 1 - k + count]
                row2 = taps[i, j, p2[j, k], n + 1 - k : n + 1 - k + count]
                for m in range(count):
                    out[m] += a1 * row1[m] + a2 * row2[m]


@numba.njit(cache=True, nogil=True, inline="always")
def _push_four_steps(out, taps_ij, u1, u2, p1, p2, g0, n, last):  # pragma: no cover
    """``out[m]`` [m] += the kernel rows ``taps_ij`` of steps ``g0 .. g0 + 3`` (= ``n``)
    at lags ``n + 1 - k + m`` times their two position shares ``u1[k]``, ``u2[k]`` [N],
    ``m < last``, in one loop."""
    k0, k1, k2, k3 = g0, g0 + 1, g0 + 2, g0 + 3
    a0, b0, a1, b1 = u1[k0], u2[k0], u1[k1], u2[k1]
    a2, b2, a3, b3 = u1[k2], u2[k2], u1[k3], u2[k3]
    d0, d1, d2, d3 = n + 1 - k0, n + 1 - k1, n + 1 - k2, n + 1 - k3
    r0, s0 = taps_ij[p1[k0], d0 : d0 + last], taps_ij[p2[k0], d0 : d0 + last]
    r1, s1 = taps_ij[p1[k1], d1 : d1 + last], taps_ij[p2[k1], d1 : d1 + last]
    r2, s2 = taps_ij[p1[k2], d2 : d2 + last], taps_ij[p2[k2], d2 : d2 + last]
    r3, s3 = taps_ij[p1[k3], d3 : d3 + last], taps_ij[p2[k3], d3 : d3 + last]
    for m in range(last):
        out[m] += (
            (a0 * r0[m] + b0 * s0[m])
            + (a1 * r1[m] + b1 * s1[m])
            + (a2 * r2[m] + b2 * s2[m])
            + (a3 * r3[m] + b3 * s3[m])
        )


@compile_lock.locked
@numba.njit(cache=True, nogil=True)
def run_steps(block: Block, kernels: Kernels, excitation: Excitation, vehicle: VehicleSteps,
              law: ContactLaw, state: State) -> int:  # fmt: skip
    """The steps of ``block``; ``state`` is updated and filled in place.

    With ``block.scatter``, ``u_block`` (nw, P, n1 - n0) gets the force of each kernel
    position (for the FFT history), and the in-window sum is pushed: the solved forces
    add their contribution to the later steps of the window in ``ahead`` (nw, n1 - n0,
    zeroed by the caller), a contiguous loop over the kernel (vectorised), instead of
    each step pulling the sum over past forces (the plain reference form). With several
    kernel positions the forces are pushed :data:`GROUP` steps at a time
    (:func:`_push_group`), each step pulling the group's earlier ones. Returns the
    number of Newton failures.
    """
    n0, n1, window_start, hist, scatter, u_block, ahead = block
    taps, p1, p2, w1, w2 = kernels
    stat, wheel_rest, roughness = excitation
    phi_t, g01_t, g1_t, cdofs = vehicle
    cw, contact, c_h, k_lin, p0, delta0, norm = law
    z, u_prev, force, wheel, rail, u1, u2, roots = state
    nw = p1.shape[0]
    n_taps = taps.shape[3]
    single = taps.shape[2] == 1
    ns = z.shape[0]
    failures = 0
    zpred = np.empty(ns)
    known = np.empty(nw)
    cmat = np.empty((nw, nw))
    f = np.zeros(nw)
    s_now = np.empty(nw)
    g0 = n0 if scatter and not single else n1  # the first step not pushed yet
    for n in range(n0, n1):
        _predict(phi_t, g01_t, z, u_prev, zpred)
        k_lo = max(window_start, n - n_taps + 1)
        for i in range(nw):
            wr = stat[i, n] + hist[i, n - n0]
            if scatter:
                wr += ahead[i, n - n0]
            for j in range(nw):
                acc = 0.0
                if scatter:
                    # the group's earlier steps, not pushed yet (:func:`_push_group`)
                    for k in range(g0, n):
                        m = n - k
                        if m < n_taps:
                            acc += (
                                u1[j, k] * taps[i, j, p1[j, k], m]
                                + u2[j, k] * taps[i, j, p2[j, k], m]
                            )
                elif single:
                    for k in range(k_lo, n):
                        acc += taps[i, j, 0, n - k] * force[j, k]
                else:
                    for k in range(k_lo, n):
                        m = n - k
                        acc += (
                            u1[j, k] * taps[i, j, p1[j, k], m] + u2[j, k] * taps[i, j, p2[j, k], m]
                        )
                wr += acc
                h0 = w1[j, n] * taps[i, j, p1[j, n], 0] + w2[j, n] * taps[i, j, p2[j, n], 0]
                cmat[i, j] = cw[i, j] + h0
            rail[i, n] = wr
            known[i] = wheel_rest[i] + zpred[cdofs[i]] - wr + roughness[i, n]
        for i in range(nw):
            f[i] = u_prev[i]
            # the Hertz root extrapolated from the last three steps, quadratically (the
            # first sweep's Newton start; later sweeps start from the sweep before)
            r0, r1, r2 = roots[0, i], roots[1, i], roots[2, i]
            s_now[i] = r0
            if r0 > 0.0 and r1 > 0.0:
                s_now[i] = 3.0 * (r0 - r1) + r2 if r2 > 0.0 else 2.0 * r0 - r1
        for _sweep in range(100):
            change = 0.0
            for i in range(nw):
                a = known[i]
                for j in range(nw):
                    if j != i:
                        a -= cmat[i, j] * f[j]
                fi, fail, s_now[i] = _contact_force(norm, i, n, a, cmat[i, i], p0[i], contact,
                                                    c_h, k_lin, delta0[i], s_now[i])  # fmt: skip
                failures += fail
                change = max(change, abs(fi - f[i]))
                f[i] = fi
            if nw == 1 or change <= 1e-12 * (abs(p0[0]) + 1.0):
                break
        _advance(zpred, g1_t, f, z)
        for i in range(nw):
            u_prev[i] = f[i]
            roots[2, i], roots[1, i], roots[0, i] = roots[1, i], roots[0, i], s_now[i]
            force[i, n] = f[i]
            u1[i, n] = w1[i, n] * f[i]
            u2[i, n] = w2[i, n] * f[i]
            if scatter:
                u_block[i, p1[i, n], n - n0] += u1[i, n]
                u_block[i, p2[i, n], n - n0] += u2[i, n]
            wheel[i, n] = wheel_rest[i] + z[cdofs[i]]
            acc = 0.0
            for j in range(nw):
                acc += (cmat[i, j] - cw[i, j]) * f[j]
            rail[i, n] += acc
        if scatter and single:
            _push(ahead, taps, u1, u2, p1, p2, n, n - n0, min(n1 - 1 - n, n_taps - 1))
        elif scatter and (n + 1 - g0 == GROUP or n == n1 - 1):
            _push_group(ahead, taps, u1, u2, p1, p2, g0, n, n0, n1)
            g0 = n + 1
    return failures


def _empty(problem: Problem) -> State:
    nw, n = problem.n_wheels, problem.n_steps
    ns = problem.phi.shape[0]
    return State(
        np.zeros(ns), np.zeros(nw), *(np.zeros((nw, n)) for _ in range(5)), np.zeros((3, nw))
    )


def _groups(problem: Problem) -> tuple[Kernels, Excitation, VehicleSteps, ContactLaw]:
    """The problem's arrays in the named groups :func:`run_steps` takes."""
    p = problem
    return (
        Kernels(p.taps, p.p1, p.p2, p.w1, p.w2),
        Excitation(p.stat, p.wheel_rest, p.roughness),
        VehicleSteps(*(np.ascontiguousarray(a.T) for a in (p.phi, p.g01, p.g1)), p.contact_dofs),
        ContactLaw(
            p.wheel_compliance, int(p.contact), float(p.hertz_constant),
            float(p.linear_stiffness), p.static_loads, p.delta0, p.norm,
        ),
    )  # fmt: skip


def run_direct(problem: Problem) -> Histories:
    """Plain reference: every step sums the whole kernel directly, O(N L)."""
    state = _empty(problem)
    hist = np.zeros((problem.n_wheels, problem.n_steps))
    dummy = np.zeros((1, 1, 1))
    block = Block(0, problem.n_steps, 0, hist, False, dummy, dummy[0])
    failures = run_steps(block, *_groups(problem), state)
    return Histories(state.force, state.wheel, state.rail, int(failures))


def default_block(n_taps: int, n_phases: int) -> int:
    """Block length balancing the direct in-block sum against the FFT history [steps]."""
    b = 2 ** int(np.round(np.log2(np.sqrt(8.0 * n_taps * max(n_phases, 1)))))
    return int(min(max(b, 64), 2048, max(64, 2 ** int(np.ceil(np.log2(n_taps))))))


@compile_lock.locked
@numba.njit(cache=True, nogil=True)
def history_spectrum(spec, ring, c, out):
    """``out[i] = sum_(j, p, q) spec[i, j, p, q] ring[j, p, (c - q) mod J]`` (complex).

    The frequency-domain delay line of uniformly partitioned overlap-save: partition
    ``q`` of each kernel times the spectrum of the input segment ``q`` blocks back.
    """
    nw_i, nw_j, n_pos, n_part, n_f = spec.shape
    for i in range(nw_i):
        for f in range(n_f):
            out[i, f] = 0.0
        for j in range(nw_j):
            for p in range(n_pos):
                for q in range(n_part):
                    slot = (c - q) % n_part
                    for f in range(n_f):
                        out[i, f] += spec[i, j, p, q, f] * ring[j, p, slot, f]


class Delay(NamedTuple):
    """The frequency-domain delay line of :func:`run_fast`, real and imaginary parts
    apart (contiguous loops the compiler vectorises): kernel partition spectra
    ``spec_re``, ``spec_im`` (nw, nw, P, J, B+1); input segment spectra ``ring_re``,
    ``ring_im`` (nw, P, J, B+1); the known half ``known_re``, ``known_im`` (nw, P, B+1)
    of the next segment (``S'_c``); the history spectrum ``acc_re``, ``acc_im``
    (nw, B+1); ``shift`` (B+1,) ``(-1)^f``; the block FFT's tables ``plan`` and
    ``lanes`` (:mod:`.block_fft`), its scratch ``work`` (2, B) and, for the transforms
    done :data:`.block_fft.LANES` at a time, ``work_lanes`` (2, LANES B)."""

    spec_re: np.ndarray
    spec_im: np.ndarray
    ring_re: np.ndarray
    ring_im: np.ndarray
    known_re: np.ndarray
    known_im: np.ndarray
    acc_re: np.ndarray
    acc_im: np.ndarray
    shift: np.ndarray
    plan: FftPlan
    work: np.ndarray
    lanes: LanesPlan
    work_lanes: np.ndarray


@numba.njit(cache=True, nogil=True)
def delay_line_sum(delay: Delay, c: int) -> None:
    """``acc[i] = sum_(j, p, q) spec[i, j, p, q] ring[j, p, (c - q) mod J]``: as
    :func:`history_spectrum`, on the split real and imaginary parts."""
    spec_re, spec_im = delay.spec_re, delay.spec_im
    ring_re, ring_im = delay.ring_re, delay.ring_im
    nw_i, nw_j, n_pos, n_part, n_f = spec_re.shape
    for i in range(nw_i):
        acc_re, acc_im = delay.acc_re[i], delay.acc_im[i]
        acc_re[:] = 0.0
        acc_im[:] = 0.0
        for j in range(nw_j):
            for p in range(n_pos):
                for q in range(n_part):
                    slot = (c - q) % n_part
                    sr, si = spec_re[i, j, p, q], spec_im[i, j, p, q]
                    rr, ri = ring_re[j, p, slot], ring_im[j, p, slot]
                    for f in range(n_f):
                        acc_re[f] += sr[f] * rr[f] - si[f] * ri[f]
                        acc_im[f] += sr[f] * ri[f] + si[f] * rr[f]


@compile_lock.locked
@numba.njit(cache=True, nogil=True)
def run_blocks(c_first, c_last, n_steps, delay: Delay, hist, u_block, ahead, kernels: Kernels,
               excitation: Excitation, vehicle: VehicleSteps, law: ContactLaw,
               state: State) -> int:  # fmt: skip
    """Blocks ``c_first <= c < c_last`` of :func:`run_fast` (block length ``B`` =
    ``ahead.shape[1]``), compiled: per block the history spectrum, its inverse FFT into
    ``hist`` (nw, B), the steps (:func:`run_steps`, ``u_block`` (nw, P, B) and ``ahead``
    (nw, B) zeroed here), then the forward FFT of the block's forces into the delay
    line. Returns the Newton failures."""
    ring_re, ring_im, known_re, known_im = (
        delay.ring_re,
        delay.ring_im,
        delay.known_re,
        delay.known_im,
    )
    shift, plan, work = delay.shift, delay.plan, delay.work
    lanes, wl = delay.lanes, delay.work_lanes
    nw, n_ph, b = u_block.shape
    n_part = ring_re.shape[2]
    failures = 0
    for c in range(c_first, c_last):
        start = c * b
        stop = min(start + b, n_steps)
        slot = c % n_part
        # ring[:, :, slot] = known, element by element: the slice assignment's shape
        # check would compile numba's formatted error message (~3.6 s of CPU cold)
        for j in range(nw):
            for p in range(n_ph):
                r_re, r_im = ring_re[j, p, slot], ring_im[j, p, slot]
                k_re, k_im = known_re[j, p], known_im[j, p]
                for f in range(b + 1):
                    r_re[f] = k_re[f]
                    r_im[f] = k_im[f]
        delay_line_sum(delay, c)
        if nw > 1:  # the wheels' transforms LANES at a time (the same results)
            irfft_rows(delay.acc_re, delay.acc_im, plan, lanes, hist, wl[0], wl[1])
        else:
            irfft_second_half(delay.acc_re[0], delay.acc_im[0], plan, hist[0], work[0], work[1])
        u_block[:] = 0.0
        ahead[:] = 0.0
        block = Block(start, stop, start, hist, True, u_block, ahead)
        failures += run_steps(block, kernels, excitation, vehicle, law, state)
        if nw * n_ph > 1:  # the phases' transforms LANES at a time (the same results)
            rfft_padded_rows(u_block.reshape((nw * n_ph, b)), plan, lanes,
                             known_re.reshape((nw * n_ph, b + 1)),
                             known_im.reshape((nw * n_ph, b + 1)), wl[0], wl[1])  # fmt: skip
        else:
            rfft_padded(u_block[0, 0], plan, known_re[0, 0], known_im[0, 0], work[0], work[1])
        for j in range(nw):
            for p in range(n_ph):
                k_re, k_im = known_re[j, p], known_im[j, p]
                r_re, r_im = ring_re[j, p, slot], ring_im[j, p, slot]
                for f in range(b + 1):
                    r_re[f] += shift[f] * k_re[f]
                    r_im[f] += shift[f] * k_im[f]
    return failures


def partition_spectra(taps: np.ndarray, b: int) -> np.ndarray:
    """``rfft([h_q, 0])`` of each kernel's partitions ``h_q = h[q B : (q + 1) B]``,
    (nw, nw, P, J, B + 1) complex."""
    nw, _, n_ph, n_taps = taps.shape
    n_part = -(-n_taps // b)
    padded = np.zeros((nw, nw, n_ph, n_part * b))
    padded[..., :n_taps] = taps
    return np.ascontiguousarray(
        np.fft.rfft(padded.reshape(nw, nw, n_ph, n_part, b), n=2 * b, axis=-1)
    )


def run_fast(
    problem: Problem,
    block: int | None = None,
    progress: Callable[[float, str], None] | None = None,
) -> Histories:
    """Partitioned-convolution loop: FFT history per block, compiled steps within it.

    Segment spectra: ``S'_c = rfft([u_(c-1), 0])`` is the known part of the segment ending
    with block ``c``; after the block, ``S_c = S'_c + (-1)^f rfft([u_c, 0])`` (a shift by
    half the segment), and ``rfft([u_c, 0])`` is ``S'_(c+1)``: one forward FFT per block.
    The blocks run compiled (:func:`run_blocks`), returning to Python only to report
    progress (about 50 times a run). :func:`run_fast_python` is the same loop with the
    blocks driven from Python and numpy's FFTs (the form before issue 11's speed-up).
    """
    taps = problem.taps
    nw, _, n_ph, n_taps = taps.shape
    n = problem.n_steps
    b = default_block(n_taps, n_ph) if block is None else int(block)
    spec = partition_spectra(taps, b)
    n_part = spec.shape[3]
    plan = fft_plan(b)
    delay = Delay(
        np.ascontiguousarray(spec.real),
        np.ascontiguousarray(spec.imag),
        *(np.zeros((nw, n_ph, n_part, b + 1)) for _ in range(2)),
        *(np.zeros((nw, n_ph, b + 1)) for _ in range(2)),
        *(np.zeros((nw, b + 1)) for _ in range(2)),
        (-1.0) ** np.arange(b + 1),
        plan,
        np.empty((2, b)),
        lanes_plan(plan),
        np.zeros((2, LANES * b)),
    )
    state = _empty(problem)
    groups = _groups(problem)
    n_blocks = -(-n // b)
    chunk = max(1, -(-n_blocks // 50)) if progress is not None else n_blocks
    hist, ahead = np.zeros((nw, b)), np.zeros((nw, b))
    u_block = np.zeros((nw, n_ph, b))
    failures = 0
    for c in range(0, n_blocks, chunk):
        failures += run_blocks(c, min(c + chunk, n_blocks), n, delay, hist, u_block, ahead,
                               *groups, state)  # fmt: skip
        if progress is not None:
            progress(c / n_blocks, "time stepping")
    return Histories(state.force, state.wheel, state.rail, int(failures))


def run_fast_python(problem: Problem, block: int | None = None) -> Histories:
    """:func:`run_fast` with the blocks driven from Python (numpy's FFTs, one compiled
    :func:`run_steps` call per block): the reference for :func:`run_blocks`."""
    taps = problem.taps
    nw, _, n_ph, n_taps = taps.shape
    n = problem.n_steps
    b = default_block(n_taps, n_ph) if block is None else int(block)
    spec = partition_spectra(taps, b)
    n_part = spec.shape[3]
    ring = np.zeros((nw, n_ph, n_part, b + 1), dtype=complex)
    known_half = np.zeros((nw, n_ph, b + 1), dtype=complex)  # S'_c
    shift = (-1.0) ** np.arange(b + 1)
    acc = np.empty((nw, b + 1), dtype=complex)
    state = _empty(problem)
    groups = _groups(problem)
    failures = 0
    u_block = np.zeros((nw, n_ph, b))
    ahead = np.zeros((nw, b))
    for c in range(-(-n // b)):
        start = c * b
        stop = min(start + b, n)
        slot = c % n_part
        ring[:, :, slot] = known_half
        history_spectrum(spec, ring, c, acc)
        hist = np.fft.irfft(acc, n=2 * b, axis=-1)[:, b : b + (stop - start)]
        u_block[:] = 0.0
        ahead[:] = 0.0
        blk = Block(start, stop, start, np.ascontiguousarray(hist), True, u_block, ahead)
        failures += run_steps(blk, *groups, state)
        known_half = np.fft.rfft(u_block, n=2 * b, axis=-1)
        ring[:, :, slot] += shift * known_half
    return Histories(state.force, state.wheel, state.rail, int(failures))


def fast_length(n: int) -> int:
    """The least ``2^a 3^b 5^c >= n``: a length numpy's FFT (pocketfft) transforms about
    as fast per sample as a power of 2 (``scipy.fft.next_fast_len``, without importing
    ``scipy.fft``)."""
    best = 1 << max(int(n) - 1, 0).bit_length()
    p5 = 1
    while p5 < best:
        p35 = p5
        while p35 < best:
            k = p35
            while k < n:
                k *= 2
            best = min(best, k)
            p35 *= 3
        p5 *= 5
    return best


def convolution_window(n_a: int, n_b: int, start: int, count: int) -> int:
    """FFT length [samples] for samples ``start .. start + count - 1`` of the full linear
    convolution of an ``n_a``- with an ``n_b``-sample sequence by one circular window:
    ``m >= max(n_a + n_b - 1 - start, start + count)`` (:func:`fast_length`), so that the
    convolution's samples from ``m`` on, which fold onto ``0 .. n_a + n_b - 2 - m``, land
    before ``start``."""
    return fast_length(max(n_a + n_b - 1 - start, start + count))


def static_rail_displacement(
    taps: np.ndarray,
    weights_before: np.ndarray,
    static_loads: np.ndarray,
    correction: np.ndarray,
    weights_now: np.ndarray,
) -> np.ndarray:
    """Rail displacement [m] under each wheel from the static loads moving along.

    ``taps`` (nw, nw, P, L) [m/N]; ``weights_before`` (nw, P, L - 1 + N) the phase weights
    of each wheel at steps ``-(L-1) .. N-1``; ``static_loads`` (nw,) [N]; ``correction``
    (nw, nw, P) [m/N] static receptance not in the kernel sum (standing wheels);
    ``weights_now`` (nw, P, N). ``sum_m h_(phase(n-m))[m] P0``: the convolution of a
    constant load history with the position-dependent kernel, by FFT.
    """
    nw, _, _, n_taps = taps.shape
    n = weights_now.shape[-1]
    start = n_taps - 1  # the full convolution's sample of step 0
    m = convolution_window(weights_before.shape[-1], n_taps, start, n)
    # sum_j P0_j sum_p (w_jp * h_ijp): the rows' products summed over the phases and the
    # loading wheels before one inverse transform per wheel (linearity), each wheel's
    # weights transformed once
    spec = np.zeros((nw, m // 2 + 1), dtype=complex)
    for j in range(nw):
        w_spec = np.fft.rfft(weights_before[j], m, axis=-1)  # (P, m // 2 + 1)
        for i in range(nw):
            h_spec = np.fft.rfft(taps[i, j], m, axis=-1)
            spec[i] += static_loads[j] * np.einsum("pf,pf->f", w_spec, h_spec)
    out = np.ascontiguousarray(np.fft.irfft(spec, m, axis=-1)[:, start : start + n])
    for i in range(nw):
        for j in range(nw):
            out[i] += static_loads[j] * np.einsum("p,pn->n", correction[i, j], weights_now[j])
    return out
