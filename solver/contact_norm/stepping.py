"""NORM at every time step: the contact law hook of the time-domain loop (compiled).

At a step the loop knows, per wheel, the approach the wheel and rail would have without
any change of force, ``T``, and the current-step compliance ``c`` [m/N] of wheel plus
rail (:mod:`solver.time_domain.loop`): the approach is ``delta = T - c F`` with ``F``
the total contact force. On a contact set ``S`` the element forces of the normal
problem (:mod:`solver.contact_norm.normal`, eq. 1) are
``f_S = A_SS^-1 (delta 1 - h_S) = delta u - w``, so ``F = delta s1 - s2`` with
``s1 = sum u``, ``s2 = sum w``, and the step's coupled equations are linear:

    F = (T s1 - s2) / (1 + c s1),    delta = T - c F.                              (1)

The active set is then corrected (tensile elements released, interpenetrating ones
added) and (1) solved again. The set of the previous step is the starting guess, and
``A_SS^-1`` is kept from step to step and updated for each element that enters
(bordering: ``[[A, b], [b', d]]^-1`` from ``A^-1`` with the Schur complement
``d - b' A^-1 b``) or leaves (the inverse downdate), O(|S|^2) each instead of a new
factorisation; it is refreshed from scratch every :data:`REFRESH_UPDATES` updates to
bound the rounding drift. Only elements with ``h_e < delta`` can interpenetrate (the
influence coefficients are positive), so only they are checked.

The gap ``h`` at step ``n`` is the profile gap minus the roughness of each element's
line at ``x_wheel(n) + x_e`` (linear interpolation of the lines' samples).
Units: m, N.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

from solver import compile_lock

#: bordering/downdating updates of the inverse before it is recomputed directly
REFRESH_UPDATES = 5000
#: most active-set corrections per step before the step is counted as a failure
MAX_CORRECTIONS = 200
#: working vectors per wheel: gap, element forces, w1, w2, set forces, two scratch
WORK_ROWS = 7


@dataclass
class NormState:
    """Arrays of the NORM contact law for ``nw`` wheels, ``n`` elements, ``N`` steps.

    ``influence`` (n, n) [m/N]; ``profile`` (n,) undeformed gap [m]; ``line`` (n,) the
    roughness line of each element, ``offset`` (n,) its x from the contact point [m];
    ``lines`` (nl, K) roughness samples [m] from ``meta[0]`` every ``meta[1]`` [m];
    ``position`` (nw, N) wheel positions [m]; the solver's working arrays ``active``,
    ``where``, ``inverse``, ``counts`` ([set size, updates since refresh, all updates,
    the step whose gap ``work[i, 0]`` holds] per wheel) and ``work`` (nw, WORK_ROWS, n)
    (the step's gap, element forces and scratch vectors: no allocation per step);
    outputs ``elements`` (nw, N) elements in contact and ``edge`` (nw, N) 1 where the
    contact reached the grid's boundary.
    """

    influence: np.ndarray
    profile: np.ndarray
    line: np.ndarray
    offset: np.ndarray
    lines: np.ndarray
    meta: np.ndarray
    position: np.ndarray
    boundary: np.ndarray
    active: np.ndarray
    where: np.ndarray
    inverse: np.ndarray
    counts: np.ndarray
    elements: np.ndarray
    edge: np.ndarray
    work: np.ndarray

    def as_tuple(self):
        return (
            self.influence, self.profile, self.line, self.offset, self.lines, self.meta,
            self.position, self.boundary, self.active, self.where, self.inverse, self.counts,
            self.elements, self.edge, self.work,
        )  # fmt: skip


def make_state(influence, profile, line, offset, lines, x0, dx_line, position, boundary):
    """A :class:`NormState` with empty contact sets (see its docstring for the arrays)."""
    n = profile.size
    nw, n_steps = position.shape
    return NormState(
        influence=np.ascontiguousarray(influence, float),
        profile=np.ascontiguousarray(profile, float),
        line=np.ascontiguousarray(line, np.int64),
        offset=np.ascontiguousarray(offset, float),
        lines=np.ascontiguousarray(lines, float),
        meta=np.array([x0, dx_line], float),
        position=np.ascontiguousarray(position, float),
        boundary=np.ascontiguousarray(boundary, np.int64),
        active=np.zeros((nw, n), np.int64),
        where=-np.ones((nw, n), np.int64),
        inverse=np.zeros((nw, n, n)),
        counts=np.array([[0, 0, 0, -1]] * nw, np.int64),
        elements=np.zeros((nw, n_steps), np.int64),
        edge=np.zeros((nw, n_steps), np.int64),
        work=np.zeros((nw, WORK_ROWS, n)),
    )


#: LLVM may reorder sums (vectorised dot products) and fuse multiply-adds; no
#: assumption on NaN or infinities (the solver's tolerances are 1e-12 relative)
_FAST = {"reassoc", "contract"}


@numba.njit(cache=True, nogil=True, fastmath=_FAST)
def _add(inv, act, where, m, k, a, h, w1, w2, ak, u):
    """Border the inverse of ``A_SS`` (size ``m``) with element ``k``; returns ``m + 1``.

    ``w1 = A_SS^-1 1`` and ``w2 = A_SS^-1 h_S`` are bordered too, in O(m). The row
    ``A[k, S]`` is gathered once into the contiguous scratch vector ``ak``, so the
    ``m`` dot products with the rows of the inverse (into the scratch ``u``) and the
    rank-1 update run over contiguous memory.
    """
    for s in range(m):
        ak[s] = a[k, act[s]]  # A symmetric: row k, not column k
    for r in range(m):
        row = inv[r]
        acc = 0.0
        for s in range(m):
            acc += row[s] * ak[s]
        u[r] = acc
    schur = a[k, k]
    su, sh = 0.0, 0.0
    for r in range(m):
        schur -= ak[r] * u[r]
        su += u[r]
        sh += u[r] * h[act[r]]
    inv_schur = 1.0 / schur
    for r in range(m):
        ur = u[r] * inv_schur
        row = inv[r]
        for s in range(m):
            row[s] += ur * u[s]
        row[m] = -ur
        w1[r] += ur * (su - 1.0)
        w2[r] += ur * (sh - h[k])
    last = inv[m]
    for r in range(m):
        last[r] = -u[r] * inv_schur
    last[m] = inv_schur
    w1[m] = (1.0 - su) * inv_schur
    w2[m] = (h[k] - sh) * inv_schur
    act[m] = k
    where[k] = m
    return m + 1


@numba.njit(cache=True, nogil=True, fastmath=_FAST)
def _remove(inv, act, where, m, q, w1, w2, c):
    """Remove the element at position ``q`` of the set (size ``m``); returns ``m - 1``.

    The element is swapped to the last place, then the inverse downdated:
    ``B^-1 = C - c c' / d`` for ``A^-1 = [[C, c], [c', d]]`` (the last row, kept apart
    in the contiguous scratch vector ``c`` so the update runs over contiguous rows).
    """
    last = m - 1
    if q != last:
        for s in range(m):
            inv[q, s], inv[last, s] = inv[last, s], inv[q, s]
        for r in range(m):
            inv[r, q], inv[r, last] = inv[r, last], inv[r, q]
        act[q], act[last] = act[last], act[q]
        w1[q], w1[last] = w1[last], w1[q]
        w2[q], w2[last] = w2[last], w2[q]
        where[act[q]] = q
    d = inv[last, last]
    for s in range(last):
        c[s] = inv[last, s]
    inv_d = 1.0 / d
    for r in range(last):
        f = c[r] * inv_d  # inv[r, last] = inv[last, r]: symmetric
        row = inv[r]
        for s in range(last):
            row[s] -= f * c[s]
        w1[r] -= f * w1[last]
        w2[r] -= f * w2[last]
    where[act[last]] = -1
    return last


@numba.njit(cache=True, nogil=True)
def _refresh(inv, act, m, a):
    """Recompute the inverse of ``A_SS`` directly (bounds the updates' rounding drift)."""
    if m == 0:
        return
    sub = np.empty((m, m))
    for r in range(m):
        for s in range(m):
            sub[r, s] = a[act[r], act[s]]
    full = np.linalg.inv(sub)
    for r in range(m):
        for s in range(m):
            inv[r, s] = full[r, s]


@numba.njit(cache=True, nogil=True, fastmath=_FAST)
def _products(inv, act, m, h, w1, w2, hs):
    """``w1 = A_SS^-1 1``, ``w2 = A_SS^-1 h_S`` directly, O(m^2) (contiguous rows;
    ``hs`` scratch for the gathered ``h_S``)."""
    for s in range(m):
        hs[s] = h[act[s]]
    for r in range(m):
        row = inv[r]
        acc1, acc2 = 0.0, 0.0
        for s in range(m):
            acc1 += row[s]
            acc2 += row[s] * hs[s]
        w1[r], w2[r] = acc1, acc2


@compile_lock.locked
@numba.njit(cache=True, nogil=True, fastmath=_FAST)
def coupled_solve(a, h, act, where, inv, counts, target, c, force_out):
    """Solve (1) with the active set for gap ``h`` (n,); returns ``(F, delta, fail)``.

    ``act``, ``where``, ``inv``, ``counts`` (one wheel's) are updated in place and
    carry the set to the next call; ``force_out`` (n,) receives the element forces.
    """
    return _solve(a, h, act, where, inv, counts, target, c, force_out, np.empty((5, h.size)))


@numba.njit(cache=True, nogil=True, fastmath=_FAST)
def _solve(a, h, act, where, inv, counts, target, c, force_out, work):
    """:func:`coupled_solve` with its vectors in ``work`` (5, n): w1, w2, f, scratch."""
    n = h.size
    m = counts[0]
    scale = 0.0
    for e in range(n):
        scale = max(scale, abs(h[e]))
    tol_g = 1e-12 * (scale + abs(target)) + 1e-18
    w1, w2, f, t1, t2 = work[0], work[1], work[2], work[3], work[4]
    if counts[1] >= REFRESH_UPDATES:
        _refresh(inv, act, m, a)
        counts[1] = 0
    _products(inv, act, m, h, w1, w2, t1)
    big_f, delta = 0.0, target
    for _ in range(MAX_CORRECTIONS):
        if m == 0:
            k = m  # 0 (m == 0): not the literal 0, which types _add apart (~0.9 s cold)
            for e in range(n):
                if h[e] < h[k]:
                    k = e
            if h[k] >= target:  # no contact: F = 0, delta = T
                counts[0] = 0
                for e in range(n):
                    force_out[e] = 0.0
                return 0.0, target, 0
            m = _add(inv, act, where, m, k, a, h, w1, w2, t1, t2)
            counts[1] += 1
            counts[2] += 1
            continue
        s1, s2 = 0.0, 0.0
        for r in range(m):
            s1 += w1[r]
            s2 += w2[r]
        big_f = (target * s1 - s2) / (1.0 + c * s1)
        delta = target - c * big_f
        tol_f = 1e-13 * abs(big_f) + 1e-300
        tensile = False
        for r in range(m):
            f[r] = delta * w1[r] - w2[r]
            if f[r] < -tol_f:
                tensile = True
        if tensile:
            for q in range(m - 1, -1, -1):
                if f[q] < -tol_f:
                    f[q] = f[m - 1]
                    m = _remove(inv, act, where, m, q, w1, w2, t1)
                    counts[1] += 1
                    counts[2] += 1
            continue
        added = False
        m_now = m
        for e in range(n):
            if where[e] < 0 and h[e] < delta:
                g = h[e] - delta
                for r in range(m_now):
                    g += a[e, act[r]] * f[r]
                if g < -tol_g:
                    m = _add(inv, act, where, m, e, a, h, w1, w2, t1, t2)
                    counts[1] += 1
                    counts[2] += 1
                    added = True
        if added:
            continue
        counts[0] = m
        for e in range(n):
            force_out[e] = 0.0
        for r in range(m):
            force_out[act[r]] = f[r]
        return big_f, delta, 0
    counts[0] = m
    return big_f, delta, 1


@compile_lock.locked
@numba.njit(cache=True, nogil=True)
def step_gap(state, i, n, h):
    """Gap [m] of wheel ``i`` at step ``n``: profile minus the lines' roughness."""
    profile, line, offset, lines, meta, position = (
        state[1],
        state[2],
        state[3],
        state[4],
        state[5],
        state[6],
    )
    x0, dxl = meta[0], meta[1]
    nk = lines.shape[1]
    xw = position[i, n]
    for e in range(profile.size):
        u = (xw + offset[e] - x0) / dxl
        k = int(np.floor(u))
        if k < 0:
            k, t = 0, 0.0
        elif k >= nk - 1:
            k, t = nk - 2, 1.0
        else:
            t = u - k
        h[e] = profile[e] - (lines[line[e], k] * (1.0 - t) + lines[line[e], k + 1] * t)


# inlined into its one compiled caller (the time-domain loop): no level of its own, whose
# compile would optimise and emit the machine code of the whole law once more
@numba.njit(cache=True, nogil=True, inline="always")
def norm_contact(state, i, n, target, c):
    """The contact law hook: total force [N] of wheel ``i`` at step ``n``, and a failure flag.

    ``target`` [m] the approach at unchanged force, ``c`` [m/N] the step compliance
    (module docstring, eq. 1). Records the contact's element count and whether it
    touched the grid boundary.
    """
    a, boundary = state[0], state[7]
    act, where, inv, counts = state[8][i], state[9][i], state[10][i], state[11][i]
    work = state[14][i]
    h, forces = work[0], work[1]
    if counts[3] != n:  # the gap once per step (a multi-wheel step calls each law again)
        step_gap(state, i, n, h)
        counts[3] = n
    big_f, _, fail = _solve(a, h, act, where, inv, counts, target, c, forces, work[2:])
    state[12][i, n] = counts[0]
    for e in boundary:
        if where[e] >= 0:
            state[13][i, n] = 1
            break
    return big_f, fail
