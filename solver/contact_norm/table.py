"""NORM by a precomputed table: the force against the approach at each wheel position.

The normal problem's force depends on the wheel position ``x`` (the roughness under the
grid) and the approach ``delta`` only, not on the vehicle, the track or the speed, so it
can be solved once on a grid of positions and approaches and read at every time step of
any run over the same rail (the literature's speed-up, e.g. Pieringer, Kropp & Nielsen,
Wear 314, 2014, precomputed contact force tables). At table position ``x_j`` (uniform
step) the contact begins at ``delta_min,j = min_e h_e(x_j)`` (the undeformed gap's
least value, :mod:`solver.contact_norm.normal` eq. 1) and the force is solved at the
approaches ``delta_min,j + Delta_k``, ``Delta_k = Delta_max (k / (K - 1))^2`` (denser
near first contact, where asperities enter the contact one after another); each ``k``
keeps its own active set and ``A_SS^-1`` from one position to the next (the compiled
solver of :mod:`solver.contact_norm.stepping` with zero compliance: prescribed
approach), so a solve costs a few set updates.

Between approach nodes ``q = F^(2/3)`` is interpolated linearly in ``Delta`` (exact for
a Hertzian contact, ``F ~ Delta^(3/2)``); between positions the force is interpolated
linearly. A time step's coupled equation ``F = F_tab(x, T - c F)`` (``T`` the approach
at unchanged force, ``c`` the step compliance, stepping eq. 1) has one root on
``[0, F_tab(x, T)]`` (its left side increases with ``F``, its right side decreases):
bracketed and solved by the Illinois regula falsi. Approaches beyond ``Delta_max``
extrapolate the last interval and are counted. Units: m, N.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

from solver import compile_lock
from solver.contact_norm.stepping import coupled_solve, make_state, step_gap

#: approach nodes per table position (the first, Delta = 0, carries no force)
APPROACH_NODES = 16
#: relative force tolerance of a table step's root
ROOT_TOLERANCE = 1e-10


@dataclass(frozen=True)
class ContactTable:
    """Positions ``x0 + j dx`` [m] (P,), first contact ``dmin`` (P,) [m], the largest
    approach ``d_max`` [m] and ``q = F^(2/3)`` (P, K) [N^(2/3)] at ``Delta_k``;
    ``edge`` (P,) 1 where the largest approach's contact reached the grid's boundary;
    ``failures`` the node solves whose active set did not converge."""

    x0: float
    dx: float
    dmin: np.ndarray
    d_max: float
    q: np.ndarray
    edge: np.ndarray
    failures: int = 0

    def force(self, x: float, delta: float) -> float:
        """Table force [N] at position ``x`` [m] and approach ``delta`` [m]."""
        return float(_table_force(self.x0, self.dx, self.dmin, self.d_max, self.q, x, delta))

    def coupled(self, x: float, target: float, compliance: float) -> float:
        """Force [N] solving ``F = F_tab(x, target - compliance F)`` (module docstring)."""
        f, _ = _table_coupled(
            self.x0, self.dx, self.dmin, self.d_max, self.q, x, target, compliance
        )
        return float(f)


def build_table(
    influence: np.ndarray,
    profile: np.ndarray,
    line: np.ndarray,
    offset: np.ndarray,
    lines: np.ndarray,
    x_line: float,
    dx_line: float,
    positions: np.ndarray,
    max_approach: float,
    boundary: np.ndarray,
    nodes: int = APPROACH_NODES,
) -> ContactTable:
    """The table over uniform ``positions`` [m] up to ``max_approach`` [m] past first contact.

    ``influence``, ``profile``, ``line``, ``offset``, ``lines``, ``boundary`` as
    :func:`solver.contact_norm.stepping.make_state` (the grid, its undeformed gap and the
    roughness lines sampled from ``x_line`` every ``dx_line`` [m]).
    """
    positions = np.asarray(positions, dtype=float)
    n = profile.size
    state = make_state(influence, profile, line, offset, lines, x_line, dx_line,
                       np.tile(positions, (nodes, 1)), boundary)  # fmt: skip
    q, dmin, edge, failures = _build(state.as_tuple(), positions.size, nodes, max_approach, n)
    dx = float(positions[1] - positions[0]) if positions.size > 1 else 1.0
    return ContactTable(float(positions[0]), dx, dmin, max_approach, q, edge, int(failures))


@compile_lock.locked
@numba.njit(cache=True, nogil=True)
def _build(state, n_pos, nodes, d_max, n):
    """Fill the table: one warm-started active set per approach node (module docstring)."""
    a, boundary = state[0], state[7]
    act, where, inv, counts = state[8], state[9], state[10], state[11]
    q = np.zeros((n_pos, nodes))
    dmin = np.empty(n_pos)
    edge = np.zeros(n_pos, np.int64)
    h = np.empty(n)
    forces = np.empty(n)
    failures = 0
    for j in range(n_pos):
        # wheel 0 as an int64, not the literal 0: the literal types step_gap apart from
        # the loop's and setup's int64 (one more specialisation, 0.5-1 s of CPU cold)
        step_gap(state, np.int64(0), j, h)
        dmin[j] = h.min()
        for k in range(1, nodes):
            f, _, fail = coupled_solve(a, h, act[k], where[k], inv[k], counts[k],
                                       dmin[j] + _node(k, nodes, d_max), 0.0, forces)  # fmt: skip
            q[j, k] = max(f, 0.0) ** (2.0 / 3.0)
            failures += fail
        for e in boundary:
            if where[nodes - 1, e] >= 0:
                edge[j] = 1
                break
    return q, dmin, edge, failures


@numba.njit(cache=True, nogil=True)
def _node(k, nodes, d_max):
    """Approach past first contact of node ``k``: ``Delta_max (k / (K - 1))^2`` [m]."""
    r = k / (nodes - 1)
    return d_max * r * r


@numba.njit(cache=True, nogil=True)
def _node_force(dmin, d_max, q, j, delta):
    """Force of table position ``j`` at approach ``delta`` (q linear in Delta)."""
    rel = delta - dmin[j]
    if rel <= 0.0:
        return 0.0
    nodes = q.shape[1]
    k = int((nodes - 1) * np.sqrt(rel / d_max))
    if k > nodes - 2:
        k = nodes - 2
    lo = _node(k, nodes, d_max)
    t = (rel - lo) / (_node(k + 1, nodes, d_max) - lo)
    qq = q[j, k] * (1.0 - t) + q[j, k + 1] * t
    return qq**1.5 if qq > 0.0 else 0.0


@compile_lock.locked
@numba.njit(cache=True, nogil=True)
def _table_force(x0, dx, dmin, d_max, q, x, delta):
    """Force at position ``x``: the two nearest table positions, linearly."""
    u = (x - x0) / dx
    n_pos = dmin.size
    j = int(np.floor(u))
    if j < 0:
        j, t = 0, 0.0
    elif j >= n_pos - 1:
        j, t = max(n_pos - 2, 0), 1.0 if n_pos > 1 else 0.0
    else:
        t = u - j
    f0 = _node_force(dmin, d_max, q, j, delta)
    if n_pos == 1:
        return f0
    return f0 * (1.0 - t) + _node_force(dmin, d_max, q, j + 1, delta) * t


@compile_lock.locked
@numba.njit(cache=True, nogil=True)
def _table_coupled(x0, dx, dmin, d_max, q, x, target, c):
    """Root of ``F - F_tab(x, target - c F)`` on ``[0, F_tab(x, target)]``; ``(F, beyond)``
    with ``beyond`` 1 if the approach passed the table's last node."""
    hi = _table_force(x0, dx, dmin, d_max, q, x, target)
    if hi <= 0.0:
        return 0.0, 0
    lo, g_lo = 0.0, -hi  # g(0) = 0 - F_tab(target) < 0
    g_hi = hi - _table_force(x0, dx, dmin, d_max, q, x, target - c * hi)  # >= 0
    side = 0
    f = hi
    for _ in range(200):
        if g_hi - g_lo == 0.0:
            break
        f = (lo * g_hi - hi * g_lo) / (g_hi - g_lo)
        g = f - _table_force(x0, dx, dmin, d_max, q, x, target - c * f)
        if abs(g) <= ROOT_TOLERANCE * hi:
            break
        if g > 0.0:
            hi, g_hi = f, g
            if side == 1:
                g_lo *= 0.5
            side = 1
        else:
            lo, g_lo = f, g
            if side == -1:
                g_hi *= 0.5
            side = -1
    u = (x - x0) / dx
    j = min(max(int(np.floor(u)), 0), dmin.size - 1)
    beyond = 1 if target - c * f - dmin[j] > d_max else 0
    return f, beyond
