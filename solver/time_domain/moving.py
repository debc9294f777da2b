"""Moving Green's functions: the rail at the moving contact, per impulse where it was.

A wheel moving at speed ``v`` over the rail feels, ``tau`` after an impulse it applied at
``x_load``, the rail displacement at ``x_load + v tau``: the moving Green's function
(the tram study, eq. 14)

    g_mov(tau) = (1 / 2 pi) int alpha(w; x_load, x_load + v tau) exp(+i w tau) dw,

the space-time Green's function read along the line ``x = v tau``. For several wheels
the response wheel is ``d`` ahead of the loading wheel's position at the impulse time:
``x_load + d + v tau`` with ``d = offset_load - offset_response``. Uniform track: one
function per wheel pair; discrete supports: a family over the load position within the
sleeper bay (the sleeper-passing excitation); finite slabs: over the position along it.

Computation: the transfer receptances at a grid of response distances, one inverse FFT
per distance (:mod:`solver.time_domain.green`), then the diagonal ``x = v tau`` by
four-point Lagrange interpolation in distance (the grid resolves the shortest rail wave
in the band), or exactly at the lag distances when that grid would be no coarser.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass

import numpy as np

from solver.interfaces import TrackModel
from solver.time_domain import least_squares
from solver.time_domain.causal_fit import WEIGHT_POWER, TrackFit, receptances, static_target
from solver.time_domain.green import (
    causality_error,
    fold_causal,
    frequency_grid,
    impulse_response,
    truncation_error,
)
from solver.time_domain.rational import (
    block_powers,
    discrete_basis,
    zero_imag_rows,
)
from solver.track import periodic

#: columns of the receptance evaluated per call and inverse FFT batch (bounds memory;
#: more on a short frequency grid, :func:`position_receptances`)
_CHUNK = 256
#: lags of a fitted kernel interpolated per block (its residue rows stay in cache)
_LAG_BLOCK = 256
_FOUR = np.arange(4)  # the four Lagrange nodes' offsets from the base index
#: causality error of the inverse-FFT transfer kernels above which the causal model's
#: transfers are used instead [-]
TRANSFER_CAUSALITY = 0.025


@dataclass(frozen=True)
class KernelFamily:
    """Moving Green's function kernels of one or several wheels.

    ``taps[i, j, p, m]`` [m/N]: rail displacement under wheel ``i`` per unit force of
    wheel ``j`` applied ``m`` steps earlier at load position ``positions[p]`` [m].
    ``period`` [m]: the load positions repeat with it (discrete supports), ``None`` for a
    family over a finite range (slabs); one position for a uniform track.
    ``static_correction[i, j, p]`` [m/N]: exact static receptance minus the kernel sum, for
    a standing wheel (zero speed), else zero. ``causality`` and ``truncation`` are the
    worst :func:`~solver.time_domain.green.causality_error` and
    :func:`~solver.time_domain.green.truncation_error` of the family.
    """

    taps: np.ndarray
    positions: np.ndarray
    period: float | None
    static_correction: np.ndarray
    causality: float
    truncation: float


def position_receptances(
    track: TrackModel,
    frequency: np.ndarray,
    positions: Sequence[float],
    distances: np.ndarray,
    grid: np.ndarray,
) -> Iterator[tuple[int, int, np.ndarray]]:
    """The track's receptances [m/N] at ``frequency`` [Hz] from a load at each of
    ``positions`` [m] to the responses ``distances[d] + grid[g]`` [m] ahead of it (the
    columns, ``d`` major): yields ``(p, start, alpha)``, ``alpha`` (nf, m) complex the
    columns ``start .. start + m`` of position ``p``, the positions in order and each
    one's columns in order, calls of at least :data:`_CHUNK` columns (and fewer than
    twice as many) or of as many as hold more values than
    :data:`~solver.track.periodic.COMPILED_ABOVE`, above which a periodic track's
    lattice sums take their compiled loop (numpy's below take about four times its CPU
    per value).

    Where one position's values are fewer than that, several positions share one call
    of the track's ``offset_receptances`` (the lattice solved once for them): its
    responses are ``zeta + offsets`` instead of ``(x_load + offsets) - x_load``, a
    round-off apart.
    """
    freq = np.asarray(frequency, dtype=float)
    compiled_above = periodic.COMPILED_ABOVE  # read here: the periodic module's setting
    offsets = (distances[:, None] + grid[None, :]).ravel()
    per_position = max(freq.size * offsets.size, 1)
    group = 1
    if hasattr(track, "offset_receptances") and per_position <= compiled_above:
        group = min(-(-(compiled_above + 1) // per_position), len(positions))
    if group > 1:
        for first in range(0, len(positions), group):
            loads = np.asarray(positions[first : first + group], dtype=float)
            both = np.asarray(track.offset_receptances(freq, loads, offsets), dtype=complex)
            for i in range(loads.size):
                yield first + i, 0, both[:, i]
        return
    least = max(_CHUNK, -(-(compiled_above + 1) // max(freq.size, 1)))
    # calls of (nearly) equal size, none below `least` columns (as a short last one was)
    n_calls = max(offsets.size // least, 1)
    bounds = [offsets.size * i // n_calls for i in range(n_calls + 1)]
    for p, x_load in enumerate(positions):
        response = (x_load + distances[:, None] + grid[None, :]).ravel()
        for start, stop in zip(bounds[:-1], bounds[1:], strict=True):
            yield p, start, receptances(track, freq, float(x_load), response[start:stop])


def _lagrange4(u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Base index and the four cubic Lagrange weights at fractional grid positions ``u``."""
    i0 = np.clip(np.floor(u).astype(int) - 1, 0, None)
    t = u - i0  # in [1, 2) for interior points
    w = np.empty((u.size, 4))
    nodes = np.arange(4.0)
    for a in range(4):
        others = nodes[nodes != a]
        w[:, a] = np.prod((t[:, None] - others) / (a - others), axis=1)
    return i0, w


def moving_kernels(
    track: TrackModel,
    positions: Sequence[float],
    distances: Sequence[float],
    speed: float,
    dt: float,
    n_taps: int,
    dx: float,
    n_near: int = 0,
    n_fft: int | None = None,
    progress: Callable[[float], None] | None = None,
) -> tuple[np.ndarray, np.ndarray, float]:
    """Moving Green's functions for load positions and response distances.

    ``positions`` [m] load positions ``x_load``; ``distances`` [m] the response's lead
    ``d`` over the load at zero lag; ``speed`` [m/s]; ``dt`` [s]; ``n_taps`` lags kept.
    The first ``n_near`` lags (where the short, fast-decaying waves of the impact still
    matter) are evaluated exactly at their distances; later lags are interpolated from
    a grid of spacing ``dx`` [m]. ``n_fft`` (default ``2 n_taps``) is the FFT length
    (``n_fft dt`` the period the Green's function must decay within). ``progress(fraction)``
    is called after each load position.
    Returns ``taps`` [m/N] shape (n_pos, n_dist, n_taps), the exact static receptance
    [m/N] at zero distance and speed shape (n_pos, n_dist) (``nan`` when ``speed > 0``),
    and the worst causality error.
    """
    n_fft = 2 * n_taps if n_fft is None else max(n_fft, 2 * n_taps)
    freq = frequency_grid(dt, n_fft)
    lags = np.arange(n_taps)
    travel = speed * dt * lags  # [m] distance the wheel moved since the impulse
    distances = np.asarray(distances, dtype=float)
    n_dist = distances.size
    if speed == 0.0:
        n_near, grid = 0, np.zeros(1)
    else:
        n_near = min(max(n_near, 0), n_taps)
        far = travel[n_near:]
        if far.size and (far[-1] - far[0]) / dx + 4.0 >= far.size:
            n_near, far = n_taps, far[:0]  # a grid would be no coarser than the lags
        grid = travel[:n_near]
        if far.size:
            start = far[0]
            grid = np.concatenate(
                [grid, start + dx * np.arange(-1, int(np.ceil((far[-1] - start) / dx)) + 3)]
            )
            i0, weights = _lagrange4((far - start) / dx + 1.0)
    taps = np.empty((len(positions), n_dist, n_taps))
    static = np.full((len(positions), n_dist), np.nan)
    worst_causality = 0.0
    near = lags[:n_near]
    columns: list[np.ndarray] = []
    for p, start, alpha in position_receptances(track, freq, positions, distances, grid):
        h = impulse_response(alpha, n_fft)
        worst_causality = max(worst_causality, causality_error(h))
        h = fold_causal(h)
        if speed == 0.0:
            static[p, start : start + alpha.shape[1]] = np.real(alpha[0])
        columns.append(h[:n_taps])
        if start + alpha.shape[1] < n_dist * grid.size:
            continue  # more of this position's columns to come
        g = np.concatenate(columns, axis=1).reshape(n_taps, n_dist, grid.size)
        columns = []
        if speed == 0.0:
            taps[p] = g[:, :, 0].T
        else:
            taps[p, :, :n_near] = g[near, :, near].T
        if speed > 0.0 and n_near < n_taps:
            far_lags = lags[n_near:]
            rows = np.stack([g[far_lags, :, n_near + i0 + a] for a in range(4)], axis=0)
            taps[p, :, n_near:] = np.einsum("alj,la->jl", rows, weights)
        if progress is not None:
            progress((p + 1) / len(positions))
    return taps, static, worst_causality


def kernel_family(
    track: TrackModel,
    offsets: np.ndarray,
    speed: float,
    dt: float,
    n_taps: int,
    dx: float,
    positions: Sequence[float] = (0.0,),
    period: float | None = None,
    n_near: int = 0,
    progress: Callable[[float], None] | None = None,
) -> KernelFamily:
    """The :class:`KernelFamily` of wheels at ``offsets`` [m] behind the leading one.

    ``positions`` [m] the load positions of the family (``period`` [m] if they tile a
    sleeper bay); other arguments as :func:`moving_kernels`.
    """
    offsets = np.asarray(offsets, dtype=float)
    n_w = offsets.size
    # response i leads load j by offset_j - offset_i
    lead = offsets[None, :] - offsets[:, None]
    taps, static, causality = moving_kernels(
        track, positions, lead.ravel(), speed, dt, n_taps, dx, n_near, progress=progress
    )
    taps = taps.reshape(len(positions), n_w, n_w, n_taps).transpose(1, 2, 0, 3)
    static = static.reshape(len(positions), n_w, n_w).transpose(1, 2, 0)
    if speed == 0.0:
        correction = static - taps.sum(axis=-1)
    else:
        correction = np.zeros_like(static)
    return KernelFamily(
        taps=np.ascontiguousarray(taps),
        positions=np.asarray(positions, dtype=float),
        period=period,
        static_correction=correction,
        causality=causality,
        truncation=truncation_error(taps),
    )


def _distance_grid(speed: float, dt: float, n_taps: int, dx: float, n_near: int):
    """The response-distance grid of the moving kernels: ``n_near`` lags exact at their
    distances, the later ones from a grid of spacing ``dx`` (four-point Lagrange, base
    index ``i0`` and weights); returns ``(n_near, grid, i0, weights)``."""
    travel = speed * dt * np.arange(n_taps)
    if speed == 0.0:
        return 0, np.zeros(1), None, None
    n_near = min(max(n_near, 0), n_taps)
    far = travel[n_near:]
    if far.size and (far[-1] - far[0]) / dx + 4.0 >= far.size:
        n_near, far = n_taps, far[:0]  # a grid would be no coarser than the lags
    grid = travel[:n_near]
    i0 = weights = None
    if far.size:
        start = far[0]
        grid = np.concatenate(
            [grid, start + dx * np.arange(-1, int(np.ceil((far[-1] - start) / dx)) + 3)]
        )
        i0, weights = _lagrange4((far - start) / dx + 1.0)
    return n_near, grid, i0, weights


def fitted_kernels(
    track: TrackModel,
    fit: TrackFit,
    distances: Sequence[float],
    speed: float,
    n_taps: int,
    dx: float,
    n_near: int = 0,
    progress: Callable[[float], None] | None = None,
    powers: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Moving Green's functions from the causal model of ``fit`` (:mod:`.causal_fit`).

    For each kernel position ``fit.positions[p]`` the track's transfer receptances to
    every response distance (``distances`` [m] the lead of the response over the load
    at zero lag, plus the distance travelled, on the grid of :func:`_distance_grid`) are
    evaluated on the fit grid and given residues with the fit's poles
    (:func:`~solver.time_domain.rational.fit_discrete`, the point receptance's weights);
    lag ``m`` of the kernel is the discrete model of the distance reached at lag ``m``
    (residues interpolated in distance, four-point Lagrange, past the near lags).
    The basis of those fits and its passivity rows are built once, and each distance's
    fit of all its grid columns is one factorisation (:class:`_FixedConstantFit`).
    ``powers``: :func:`~solver.time_domain.rational.block_powers` of the fit's poles
    for ``n_taps`` lags (``E_k^(m-1)``), if the caller has them already.
    Returns ``taps`` [m/N] (n_pos, n_dist, n_taps) and the static receptance the kernel
    sums to at zero speed (n_pos, n_dist) [m/N] (``nan`` when ``speed > 0``).
    """
    dt = fit.discrete.dt
    positions = fit.positions
    distances = np.asarray(distances, dtype=float)
    n_dist = distances.size
    n_near, grid, i0, weights = _distance_grid(speed, dt, n_taps, dx, n_near)
    if powers is None:
        powers = block_powers(fit.poles, dt, n_taps)  # (L, n)
    if speed != 0.0:
        p_ri = np.concatenate([powers.real, -powers.imag], axis=1)  # (L, 2 n)
    grid_fit = _FixedConstantFit(fit)
    taps = np.empty((positions.size, n_dist, n_taps))
    static = np.full((positions.size, n_dist), np.nan)
    pieces: list[np.ndarray] = []
    for p, start, part in position_receptances(track, fit.frequency, positions, distances, grid):
        pieces.append(part)
        if start + part.shape[1] < n_dist * grid.size:
            continue  # more of this position's columns to come
        alpha = np.concatenate(pieces, axis=1)
        pieces = []
        alpha[0] = static_target(alpha[0])
        alpha = alpha.reshape(-1, n_dist, grid.size)
        grid_fit.forget()  # the factorisations of the last position's weights
        for d in range(n_dist):
            # weights of this distance's own size (relative accuracy of a transfer where
            # the point receptance is large); its lag-0 column's direct term (the point
            # model's for the wheel itself) for all its columns, so its lags agree
            weight = group_weight(fit, p, alpha[:, d, 0])
            if distances[d] == 0.0:  # the wheel itself: the point model's direct term
                c0 = float(fit.discrete.constant[p])
            else:
                c0 = grid_fit.direct_term(alpha[:, d, 0], weight)
            res = grid_fit.residues(alpha[:, d], weight, c0)  # (n_grid, n)
            if speed == 0.0:
                taps[p, d] = (powers @ res[0]).real
                static[p, d] = alpha[0, d, 0].real
            else:
                # Re(P r) = [Re P, -Im P] . [Re r, Im r]; the far lags' residues
                # interpolated from their four grid rows, a block of lags at a time
                rr = np.concatenate([res.real, res.imag], axis=1)  # (n_grid, 2 n)
                taps[p, d, :n_near] = np.einsum("mk,mk->m", p_ri[:n_near], rr[:n_near])
                for s in range(n_near, n_taps, _LAG_BLOCK):
                    # the block's lags against every grid row they read (a few more
                    # products than the four each needs, in one matrix product)
                    far = slice(s - n_near, min(s + _LAG_BLOCK, n_taps) - n_near)
                    g0, g1 = n_near + i0[far.start], n_near + i0[far.stop - 1] + 4
                    at_rows = p_ri[s : s + _LAG_BLOCK] @ rr[g0:g1].T
                    at_rows = np.take_along_axis(
                        at_rows, (i0[far] - i0[far.start])[:, None] + _FOUR, 1
                    )
                    taps[p, d, s : s + _LAG_BLOCK] = np.einsum("la,la->l", weights[far], at_rows)
            taps[p, d, 0] += c0
        if progress is not None:
            progress((p + 1) / positions.size)
    return taps, static


class _FixedConstantFit:
    """The residues of :func:`~solver.time_domain.rational.fit_discrete` with the poles of
    ``fit`` and a direct term fixed, for many responses sharing one weight (the grid
    columns of one response distance), with the rows ``Im H_d = 0`` of the fit's
    passivity re-weighting (``fit.passive_frequency``, ``fit.passive_weight``).

    The basis (partial fractions ``1 / (z - E_k)`` on the fit grid) and those rows do not
    depend on the load position or the distance: built once. Each weight's system
    ``A x = b`` (real and imaginary rows, then the extra rows; columns scaled to unit
    norm) is solved for all its responses from one thin SVD ``A = U S V^T``,
    ``x = V S^-1 U^T b`` with singular values below ``eps max(rows, n)`` of the largest
    dropped: the minimum-norm least-squares solution ``numpy.linalg.lstsq`` (LAPACK
    ``gelsd``, the same cut) returns (Golub & Van Loan, Matrix Computations, 4th ed.,
    §5.5.1), to rounding, at the cost of one ``U^T b`` product for the right-hand sides.
    A weight met again since :meth:`forget` (the caller's position: on a symmetric track
    the distances ``-d`` and ``+d`` have one lag-0 receptance, so one weight) reuses its
    factorisation and direct term: the same matrix, the same numbers.
    """

    def __init__(self, fit: TrackFit) -> None:
        from solver.time_domain.vector_fit import _split

        dt = fit.discrete.dt
        self.real, self.cplx = _split(fit.poles)
        self.phi = discrete_basis(fit.frequency, self.real, self.cplx, dt)
        self.zero_rows = zero_imag_rows(
            fit.passive_frequency, fit.passive_weight, self.real, self.cplx, dt
        )
        self._phi_direct: np.ndarray | None = None  # with the direct term's column
        # the factorisations and direct terms of the weights (and lag-0 responses) met
        # since forget(): a symmetric track's distances -d and +d have the same lag-0
        # receptance bit for bit (a continuous track's, |x - x_load|), so the same weight
        # and direct term, and their systems the same matrix
        self._svd: dict[bytes, tuple[np.ndarray, ...]] = {}
        self._direct: dict[bytes, float] = {}

    def forget(self) -> None:
        """Drop the factorisations kept by :meth:`residues` and :meth:`direct_term`."""
        self._svd.clear()
        self._direct.clear()

    def direct_term(self, response: np.ndarray, weight: np.ndarray) -> float:
        """The direct term [m/N] of ``fit_discrete(fit.frequency, response, fit.poles,
        dt, weight)`` (residues and direct term fitted, no ``Im H_d = 0`` rows) for one
        response (nf,) [m/N], weight (nf,): the same least squares
        (:func:`~.least_squares.weighted_lstsq`) on the same basis, which is built once
        here instead of once per response distance."""
        b = np.asarray(response, dtype=complex).reshape(-1, 1)
        w = np.asarray(weight, dtype=float)
        key = b.tobytes() + w.tobytes()
        known = self._direct.get(key)
        if known is not None:  # the same least squares, met since forget()
            return known
        if self._phi_direct is None:
            ones = np.ones((self.phi.shape[0], 1))
            self._phi_direct = np.concatenate([self.phi, ones], axis=1)
        coef = least_squares.weighted_lstsq(self._phi_direct, b, w, None)
        out = self._direct[key] = float(coef[self.phi.shape[1]].astype(float)[0])
        return out

    def residues(self, response: np.ndarray, weight: np.ndarray, constant: float) -> np.ndarray:
        """Complex residues ``c_k`` (n_resp, n_poles) [m/N] of the columns of ``response``
        (nf, n_resp) [m/N] with the direct term ``constant`` [m/N], weight ``weight`` (nf,)."""
        from solver.time_domain.vector_fit import _complex_residues

        nf = self.phi.shape[0]
        key = np.ascontiguousarray(weight, dtype=float).tobytes()
        factors = self._svd.get(key)
        if factors is None:  # else the same matrix, factored since forget()
            a = weight[:, None] * self.phi
            rows = [a.real, a.imag] if self.zero_rows is None else [a.real, a.imag, self.zero_rows]
            a = np.concatenate(rows, axis=0)
            norms = np.linalg.norm(a, axis=0)
            norms[norms == 0.0] = 1.0
            u, sv, vt = np.linalg.svd(a / norms, full_matrices=False)
            keep = sv > np.finfo(float).eps * max(a.shape) * sv[0]
            factors = self._svd[key] = (u[:, keep], sv[keep], vt[keep], norms)
        u, sv, vt, norms = factors
        b_re = weight[:, None] * (response.real - constant)
        b_im = weight[:, None] * response.imag
        utb = u[:nf].T @ b_re + u[nf : 2 * nf].T @ b_im  # the extra rows' targets are 0
        coef = (vt.T @ (utb / sv[:, None])) / norms[:, None]
        return np.ascontiguousarray(_complex_residues(coef, self.real.size).T)


def group_weight(fit: TrackFit, p: int, lag0: np.ndarray) -> np.ndarray:
    """Least-squares weights of the receptances read at one response distance: as the
    point receptance's (:func:`~.causal_fit.fit_track`), with the distance's own
    receptance at lag 0 in place of the point receptance (floored at 1e-6 of the point
    peak), so that a transfer is fitted relative to its own size."""
    point = np.abs(fit.exact[:, p])
    peak = np.max(point)
    scale = np.maximum(np.abs(lag0), 1e-6 * peak)
    own_peak = max(float(np.max(np.abs(lag0))), 1e-6 * peak)
    base = fit.weight[:, p] * (np.maximum(point, 1e-12 * peak) * peak) ** WEIGHT_POWER
    return base / (scale * own_peak) ** WEIGHT_POWER


def fitted_kernel_family(
    track: TrackModel,
    fit: TrackFit,
    offsets: np.ndarray,
    speed: float,
    n_taps: int,
    dx: float,
    period: float | None = None,
    n_near: int = 0,
    progress: Callable[[float], None] | None = None,
    fitted_transfers: bool = False,
    fallback: bool = True,
) -> KernelFamily:
    """The :class:`KernelFamily` of wheels at ``offsets`` [m] behind the leading one:
    each wheel's own moving kernel from the causal model ``fit`` (positions
    ``fit.positions``, ``period`` [m] if they tile a sleeper bay; :func:`fitted_kernels`),
    the kernels between wheels from the track's transfer receptances by inverse FFT
    (:func:`moving_kernels`: a transfer to a wheel metres away winds its phase too fast
    for the point receptance's poles, 20 % error at 2 kHz over 12 m on a Winkler beam),
    unless those are not causal (more than ``TRANSFER_CAUSALITY`` of their RMS at
    negative times), or ``fitted_transfers``, when they come from the causal model too
    (whose poles the transfers then placed as well: :func:`~.causal_fit.fit_track`
    ``leads``): one pole set for the whole matrix, which its passivity enforcement
    (:mod:`.passivity`) perturbs.
    Without ``fallback``, the inverse-FFT transfers are kept whatever their causality
    (the caller refits the poles with the transfers: with the point receptance's poles
    alone, a transfer 7 m away on the ballasted track is off by 90 % of the point
    receptance at 2 kHz).
    Its ``causality`` is that of the transfer kernels used (0 for fitted ones)."""
    offsets = np.asarray(offsets, dtype=float)
    n_w = offsets.size
    n_pos = fit.positions.size
    lead = (offsets[None, :] - offsets[:, None]).ravel()  # response i leads load j
    own = lead == 0.0
    taps = np.empty((n_pos, lead.size, n_taps))
    static = np.full((n_pos, lead.size), np.nan)
    powers = block_powers(fit.poles, fit.discrete.dt, n_taps)  # shared by both calls
    t_own, s_own = fitted_kernels(
        track, fit, np.zeros(1), speed, n_taps, dx, n_near, progress, powers
    )
    taps[:, own], static[:, own] = t_own, s_own
    causality = 0.0
    if not np.all(own):
        others, index = np.unique(lead[~own], return_inverse=True)
        if fitted_transfers:
            t_tr, s_tr, causality = np.empty(0), np.empty(0), np.inf
        else:
            t_tr, s_tr, causality = moving_kernels(
                track, fit.positions, others, speed, fit.discrete.dt, n_taps, dx, n_near
            )
        if fitted_transfers or (fallback and causality > TRANSFER_CAUSALITY):
            t_tr, s_tr = fitted_kernels(
                track, fit, others, speed, n_taps, dx, n_near, powers=powers
            )
            causality = 0.0
        # no instantaneous coupling between wheels metres apart (waves take
        # milliseconds): a band-limited transfer's lag 0 is an artefact, and it can
        # outweigh the wheels' own current-step compliances in the coupled contact solve
        t_tr[:, :, 0] = 0.0
        taps[:, ~own], static[:, ~own] = t_tr[:, index], s_tr[:, index]
    taps = taps.reshape(n_pos, n_w, n_w, n_taps).transpose(1, 2, 0, 3)
    static = static.reshape(n_pos, n_w, n_w).transpose(1, 2, 0)
    correction = static - taps.sum(axis=-1) if speed == 0.0 else np.zeros_like(static)
    return KernelFamily(
        taps=np.ascontiguousarray(taps),
        positions=np.asarray(fit.positions, dtype=float),
        period=period,
        static_correction=correction,
        causality=float(causality),
        truncation=truncation_error(taps),
    )
