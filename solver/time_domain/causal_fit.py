"""The causal model of a track's receptances that the time domain integrates.

The track's own receptances (hysteretic loss factors included) are fitted over the
analysis band by stable pole/residue models sharing one pole set
(:mod:`.vector_fit`): the point receptances at the kernel positions and the transfer
receptances between the wheels pick the poles; every receptance the moving Green's
functions need then gets its residues with those poles (:mod:`.moving`), and its
kernel is the discrete-time model with those poles whose transform is fitted to the
receptance (:class:`~.rational.DiscreteModel`; the continuous model is what the result
reports, ``track.receptance.fit``).

The fit error is ``max_f |H_fit - H| / max_f |H_point|`` over the fit band, with
``H_point`` the driving-point receptance at the same load position (a transfer
receptance is measured against the point receptance it is a part of, not against its
own, possibly tiny, peak). The number of poles is raised (:data:`POLE_COUNTS`) until
the error is at most the tolerance; a constant loss factor is not causal, so a large
one over a wide band may not reach it (the best fit is kept and the caller warns).
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

from solver.interfaces import TrackModel
from solver.time_domain.rational import DiscreteColumnFit, DiscreteModel, fit_discrete, foh_taps
from solver.time_domain.vector_fit import (
    PoleResidueModel,
    fit_residues_passive_constant,
    vector_fit_poles,
)

#: fit error bound (default) [-]
FIT_TOLERANCE = 0.01
#: fit error above which the time domain refuses to run [-]
FIT_LIMIT = 0.5
#: pole counts tried in turn (complex pairs, so even)
POLE_COUNTS = (12, 20, 30, 40, 60)
#: more pole counts tried when a frequency-wise bound is asked (``local_tolerance``)
LOCAL_POLE_COUNTS = (80, 100)
#: vector-fitting iterations per pole count
ITERATIONS = 10
#: log-spaced points added to the analysis grid
LOG_POINTS = 300
#: analysis-grid points kept (evenly decimated) in the fit grid
FIT_POINTS = 800
#: the fit band ends below this fraction of the sample rate
NYQUIST_FRACTION = 0.45
#: point receptances (kernel positions) used to place the poles
POSITIONS_FOR_POLES = 4
#: exponent of the least-squares weight ``1 / (|H| max|H|)^p`` (0 uniform, 0.5 relative)
WEIGHT_POWER = 0.25
#: log-spaced points above the analysis band, up to 0.45 / dt, and their weight
ABOVE_POINTS, ABOVE_WEIGHT = 40, 0.1
#: log-spaced points below the band, down to a tenth of its lowest frequency, their weight
BELOW_POINTS, BELOW_WEIGHT = 20, 0.3
#: weight of the static (0 Hz) point, which sets the static deflection of the run
STATIC_WEIGHT = 3.0
#: fits whose :func:`gain` exceeds this are ill-conditioned and not used
GAIN_LIMIT = 200.0
#: loss angle [rad] at a tenth of the band's lowest frequency above which a receptance
#: counts as hysteretic (a rail's or slab's own loss factor of 0.01-0.02 does not)
HYSTERETIC_ANGLE = 0.03
#: relative difference of two positions' fit errors taken as a tie (round-off) [-]
WORST_TIE = 1e-9
#: passivity re-weighting: tolerated ``Im H_d / max |H|``, row weight (times the largest
#: fit weight), rounds
PASSIVITY_TOLERANCE, PASSIVITY_WEIGHT, PASSIVITY_ITERATIONS = 1e-4, 10.0, 6


@dataclass(frozen=True)
class TrackFit:
    """Poles of a track's causal model, its point receptances and how well they fit.

    ``frequency`` [Hz] the fit grid (:func:`fit_band`): 0 Hz, below the band, the
    analysis band (``in_band``, where the errors are measured) and above it up to
    ``0.45 / dt``; ``weight`` (nf, n_pos) the least-squares weights (see
    :func:`fit_track`); ``point`` the continuous model of the point receptance at each
    kernel position (one response each: the model reported to the user), ``discrete``
    the time domain's kernel model with the same poles (:class:`DiscreteModel`);
    ``exact`` (nf, n_pos) [m/N] the track's own values (0 Hz: :func:`static_target`);
    ``error`` the worst in-band error of the discrete point models [-] (of the
    continuous ones: ``continuous_error``); ``positions`` [m] the kernel positions.
    """

    frequency: np.ndarray
    in_band: np.ndarray
    weight: np.ndarray
    point: PoleResidueModel
    discrete: DiscreteModel
    exact: np.ndarray
    error: float
    continuous_error: float
    tolerance: float
    positions: np.ndarray
    #: frequencies [Hz] and weights of the passivity rows ``Im H_d = 0``
    passive_frequency: np.ndarray
    passive_weight: np.ndarray
    #: ``max_f |H_fit - H| / |H_point(f)|`` in band over the fitted receptances (point and
    #: transfers; :func:`local_error`) [-]
    local_max_error: float = float("nan")
    #: the frequency-wise bound on ``local_max_error`` that the fit was asked to meet
    #: (``None``: the bound against the peak alone) [-]
    local_tolerance: float | None = None

    @property
    def poles(self) -> np.ndarray:
        return self.point.poles

    @property
    def relative_error(self) -> float:
        """``max_f |H_fit - H| / |H|`` of the discrete point models in band [-]."""
        f = self.band
        exact = self.exact[self.in_band]
        return float(np.max(np.abs(self.discrete(f) - exact) / np.abs(exact)))

    @property
    def constant(self) -> bool:
        """Whether the model has a direct term (a receptance that tends to a constant)."""
        return bool(np.any(self.point.constant != 0.0))

    @property
    def band(self) -> np.ndarray:
        """The analysis band's frequencies [Hz]."""
        return self.frequency[self.in_band]

    @property
    def hysteretic(self) -> bool:
        """Whether the point receptance's loss angle stays finite towards 0 Hz (hysteretic
        damping) instead of vanishing like ``w`` (viscous): :func:`loss_angle_test`."""
        return loss_angle_test(self.exact[1, 0], self.exact[int(np.argmax(self.in_band)), 0])

    @property
    def worst_position(self) -> float:
        """The kernel position [m] whose point receptance fits worst; of positions whose
        errors agree within ``WORST_TIE`` (a symmetric track's mirrored positions, equal
        to round-off) the largest, so that round-off does not pick between them."""
        err = point_error(self.discrete, self.band, self.exact[self.in_band])
        tied = err >= np.max(err) * (1.0 - WORST_TIE)
        return float(np.max(self.positions[tied]))


def loss_angle_test(low: complex, band: complex) -> bool:
    """Whether a point receptance is hysteretic: its loss angle at a tenth of the band's
    lowest frequency (``low`` [m/N]) is above ``HYSTERETIC_ANGLE`` and more than half
    what it is at the band's lowest frequency (``band``); a viscous one vanishes like
    ``w`` towards 0 Hz."""
    angle_low = abs(low.imag) / max(abs(low.real), 1e-300)
    angle_band = abs(band.imag) / max(abs(band.real), 1e-300)
    return bool(angle_low > HYSTERETIC_ANGLE and angle_low > 0.5 * angle_band)


def hysteretic_receptance(track: TrackModel, positions: np.ndarray,
                          analysis_frequencies: np.ndarray, dt: float) -> bool:  # fmt: skip
    """:attr:`TrackFit.hysteretic` of the point receptance at ``positions[0]`` [m] before
    any fit (two receptance values on the fit grid, :func:`fit_band`)."""
    freq, in_band, _ = fit_band(analysis_frequencies, dt)
    x = float(positions[0])
    pair = receptances(track, freq[[1, int(np.argmax(in_band))]], x, np.array([x]))[:, 0]
    return loss_angle_test(pair[0], pair[1])


@contextlib.contextmanager
def one_blas_thread() -> Iterator[None]:
    """One BLAS thread inside (threadpoolctl): the fit's hundreds of small QR and
    least-squares solves (2000 x 60) cost ten times more with the default threads
    (9.4 s instead of 0.9 s of QR for ballasted_flat_300kmh on 2 loaded cores)."""
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:  # pragma: no cover - an optional speed-up
        yield
        return
    with threadpool_limits(limits=1, user_api="blas"):
        yield


def fit_band(analysis_frequencies: np.ndarray, dt: float):
    """The fit grid [Hz]: 0 Hz (the static receptance), ``BELOW_POINTS`` log-spaced points
    from a tenth of the band's lowest frequency up to it, the analysis grid below
    ``0.45 / dt`` (decimated evenly to at most ``FIT_POINTS`` points) with ``LOG_POINTS``
    log-spaced points over the same band, then ``ABOVE_POINTS`` log-spaced points up to
    the Nyquist frequency ``0.5 / dt``; its in-band mask and weights (``STATIC_WEIGHT`` at 0 Hz,
    ``BELOW_WEIGHT`` below the band, ``ABOVE_WEIGHT`` above it, 1 in it)."""
    f = np.asarray(analysis_frequencies, dtype=float)
    top = NYQUIST_FRACTION / dt
    f = f[(f > 0.0) & (f <= top)]
    if f.size < 4:
        raise ValueError("the analysis band has fewer than 4 frequencies below Nyquist")
    # above the band up to the Nyquist frequency itself, where the kernel's transform
    # sets the loop's stability (solver.time_domain.stability)
    above = np.geomspace(f[-1], 0.5 / dt, ABOVE_POINTS + 1)[1:]
    below = np.geomspace(0.1 * f[0], f[0], BELOW_POINTS + 1)[:-1]
    step = -(-f.size // FIT_POINTS)
    band = np.union1d(np.append(f[::step], f[-1]), np.geomspace(f[0], f[-1], LOG_POINTS))
    full = np.concatenate([[0.0], below, band, above])
    index = np.arange(full.size)
    in_band = (index > below.size) & (index <= below.size + band.size)
    weight = np.where(in_band, 1.0, np.where(index <= below.size, BELOW_WEIGHT, ABOVE_WEIGHT))
    weight[0] = STATIC_WEIGHT
    return full, in_band, weight


def static_target(alpha: np.ndarray) -> np.ndarray:
    """The static receptance the time domain uses [m/N]: the track's own where it is real;
    where a loss factor makes it complex (no causal model has a complex static
    receptance), the compliance of the real part of its dynamic stiffness,
    ``1 / Re(1 / alpha(0))`` (``1 / k`` for one element ``k (1 + i eta)``)."""
    alpha = np.asarray(alpha, dtype=complex)
    real = np.abs(alpha.imag) <= 1e-9 * np.abs(alpha)
    safe = np.where(alpha == 0, 1.0, alpha)
    stiff = np.real(1.0 / safe)
    return np.where(
        real, alpha.real, np.where(stiff != 0, 1.0 / np.where(stiff != 0, stiff, 1), 0.0)
    )


def receptances(track: TrackModel, frequency: np.ndarray, x_load: float, x: np.ndarray):
    """``track.transfer_receptance`` [m/N] at ``frequency`` [Hz], complex (nf, nx)."""
    return np.array(track.transfer_receptance(frequency, x_load, x), dtype=complex)


def point_receptances(track: TrackModel, frequency: np.ndarray, positions: np.ndarray):
    """Point receptances [m/N] at each of ``positions`` [m], complex (nf, npos): in one
    call where the model takes several loads at once (``offset_receptances``: a
    periodic track's lattice solved once per frequency for every load position, bitwise
    equal to the loads one by one on a ballasted track), else load by load."""
    if hasattr(track, "offset_receptances"):
        both = track.offset_receptances(frequency, positions, np.zeros(1))
        return np.array(both[:, :, 0], dtype=complex)
    return np.column_stack(
        [receptances(track, frequency, float(x), np.array([float(x)]))[:, 0] for x in positions]
    )


def gain(model: PoleResidueModel, peak: float) -> float:
    """``sum_k |r_k| / |Re p_k|`` over ``peak`` [-]: the L1 bound of the impulse response
    against the receptance's peak; large when poles cancel with huge residues
    (an ill-conditioned fit)."""
    return float(np.max(np.sum(np.abs(model.residues) / np.abs(model.poles.real)[:, None],
                               axis=0)) / peak)  # fmt: skip


def point_error(model: PoleResidueModel, frequency: np.ndarray, exact: np.ndarray) -> np.ndarray:
    """``max_f |H_fit - H| / max_f |H|`` per response [-]."""
    peak = np.max(np.abs(exact), axis=0)
    return np.max(np.abs(model(frequency) - exact), axis=0) / np.where(peak > 0, peak, 1.0)


def fit_track(
    track: TrackModel,
    positions: np.ndarray,
    leads: np.ndarray,
    analysis_frequencies: np.ndarray,
    dt: float,
    tolerance: float = FIT_TOLERANCE,
    min_poles: int = 0,
    distances: np.ndarray | None = None,
    local_tolerance: float | None = None,
    local_floor: float = 0.0,
    exact: np.ndarray | None = None,
) -> TrackFit:
    """Poles for the receptances of ``track`` at load ``positions`` [m] (their point
    receptances), between wheels ``leads`` [m] apart and at ``distances`` [m] (transfer
    receptances from the first position; those a moving kernel reads), raised in number
    (from ``min_poles``) until the point error of the discrete kernel models
    (:func:`~solver.time_domain.rational.fit_discrete`) is below ``tolerance``.

    Least-squares weights ``1 / (|H_point(f)| max|H_point|)^WEIGHT_POWER``: between
    uniform (the error against the peak) and ``1 / |H|`` (relative accuracy at every
    frequency, which the coupled wheel/rail response needs where the track is stiff);
    the transfer receptances weighted by the point receptance at their load position.

    ``local_tolerance`` (a causal receptance: viscous or causal damping) also bounds the
    error frequency by frequency, ``max_f |H_fit(f) - H(f)| / (|H_point(f)| +
    local_floor)`` in band (:func:`local_error`, ``local_floor`` [m/N] the contact
    compliance): the coupled wheel/rail force errs by about that (more near the contact
    resonance), where the bound against the peak lets a receptance at 1-2 kHz, ten
    times below its peak, be off by several per cent (the two-layer track's four-wheel
    kernels: 10 % at 2 kHz with 40 poles). Up to ``LOCAL_POLE_COUNTS`` poles are tried;
    among the fits within ``tolerance`` of the peak, the one with the least
    ``max(error / tolerance, local / local_tolerance)`` is kept.

    ``exact``: the point receptances at ``positions`` on the fit grid (0 Hz:
    :func:`static_target`) [m/N], if the caller has them: the ``exact`` of an earlier
    fit of the same track, positions, analysis frequencies and ``dt`` (the refit with
    the moving kernels' transfers, :func:`~solver.time_domain.simulate._pole_fit`)."""
    freq, in_band, w_full = fit_band(analysis_frequencies, dt)
    positions = np.asarray(positions, dtype=float)
    if exact is None:
        exact = point_receptances(track, freq, positions)
        exact[0] = static_target(exact[0])
    pick = np.unique(np.linspace(0, positions.size - 1, min(POSITIONS_FOR_POLES, positions.size))
                     .round().astype(int))  # fmt: skip
    cols = [exact[:, pick]]
    extra = np.zeros(0) if distances is None else np.asarray(distances, dtype=float)
    others = np.unique(np.round(np.concatenate([np.asarray(leads, dtype=float), extra]), 9))
    others = others[others != 0.0]
    if others.size:
        transfer = receptances(track, freq, float(positions[0]), positions[0] + others)
        transfer[0] = static_target(transfer[0])
        cols.append(transfer)
    response = np.concatenate(cols, axis=1)
    peak = np.max(np.abs(response[:, : pick.size]))
    scale = np.abs(response[:, : pick.size])
    scale = np.concatenate([scale, np.repeat(scale[:, :1], response.shape[1] - pick.size, 1)], 1)
    weight = w_full[:, None] / (np.maximum(scale, 1e-12 * peak) * peak) ** WEIGHT_POWER
    w_point = w_full[:, None] / (np.maximum(np.abs(exact), 1e-12 * peak) * peak) ** WEIGHT_POWER
    f_start = (max(freq[1], freq[in_band][0] / 3.0), freq.max())
    best: TrackFit | None = None
    best_key: tuple = (True, True, np.inf)
    counts = POLE_COUNTS + (LOCAL_POLE_COUNTS if local_tolerance is not None else ())
    for n_poles in [n for n in counts if n >= min_poles] or counts[-1:]:
        if (
            n_poles in LOCAL_POLE_COUNTS
            and best is not None
            and (best_key[0] or best.error > tolerance)
        ):
            break  # more poles only for a fit good against the peak but not frequency-wise
        poles = vector_fit_poles(freq, response, n_poles, weight, ITERATIONS, f_start,
                                 constant=False)  # fmt: skip
        # a negative direct term is no mass or spring: then none
        point = fit_residues_passive_constant(freq, exact, poles, w_point)
        # lag 0 at least the first-order-hold current-step compliance of the continuous
        # model, int g(s) (1 - s / dt) ds over the first step (rational.foh_taps)
        floor = foh_taps(point, dt, 1)[0]
        discrete, zero, zero_w = _passive_discrete(freq, exact, point.poles, dt, w_point,
                                                   floor)  # fmt: skip
        err = float(np.max(point_error(discrete, freq[in_band], exact[in_band])))
        local = local_error(discrete(freq[in_band]) - exact[in_band], exact[in_band], local_floor)
        if response.shape[1] > pick.size:  # transfers, against the point peak in band
            tr = response[:, pick.size :]
            tr_model = fit_discrete(freq, tr, point.poles, dt, weight[:, pick.size])
            diff = tr_model(freq[in_band]) - tr[in_band]
            miss = np.max(np.abs(diff), axis=0)
            err = max(err, float(np.max(miss)) / float(np.max(np.abs(exact[in_band]))))
            local = max(local, local_error(diff, exact[in_band, :1], local_floor))
        score = err if local_tolerance is None else max(err / tolerance, local / local_tolerance)
        c_err = float(np.max(point_error(point, freq[in_band], exact[in_band])))
        bad = bool(gain(point, peak) > GAIN_LIMIT)
        # main's order (the error against the peak) until that bound holds, then the
        # frequency-wise score among the fits that hold it
        met = err <= tolerance
        key = (bad, not met, (score if met else err) if not bad else gain(point, peak))
        if key < best_key:
            best = TrackFit(freq, in_band, w_point, point, discrete, exact, err, c_err,
                            tolerance, positions, zero, zero_w, local, local_tolerance)  # fmt: skip
            best_key = key
        if score <= (tolerance if local_tolerance is None else 1.0) and not bad:
            break
    assert best is not None
    return best


def local_error(diff: np.ndarray, point: np.ndarray, floor: float = 0.0) -> float:
    """``max_f max_j |diff[f, j]| / (|point[f]| + floor)`` [-]: an error (nf, n) against
    the point receptance (nf, 1) or (nf, n) at the same frequency [m/N], plus ``floor``
    [m/N] (the contact's compliance, in series with the track: near an antiresonance of
    the point receptance the coupled force does not see a small absolute error)."""
    return float(np.max(np.abs(diff) / np.maximum(np.abs(point) + floor, 1e-300)))


def _discrete_columns(freq, exact, poles, dt, weight, zero_imag=None, zero_weight=None,
                      floor=None, columns=None):  # fmt: skip
    """:func:`fit_discrete` of each column of ``exact`` with its own weight column, the
    direct term (the kernel's lag 0, the current-step compliance) at least ``floor``
    (n_col,) [m/N] (default 0): a hysteretic receptance, not causal, can leave the free
    fit a negative one, which no passive track has. All columns in one call (one basis),
    then those below their floor again with the direct term fixed there. ``columns``
    (a :class:`~.rational.DiscreteColumnFit` of these arguments) solves from its
    triangles instead."""
    low = np.zeros(exact.shape[1]) if floor is None else np.maximum(np.asarray(floor), 0.0)
    if columns is None:
        columns = DiscreteColumnFit(freq, exact, poles, dt, weight)
    fit = columns.fit(zero_imag, zero_weight)
    residues, constant = fit.residues.copy(), fit.constant.copy()
    again = np.flatnonzero(constant < low)
    if again.size:
        fixed = columns.fit(zero_imag, zero_weight, again, low[again])
        residues[:, again], constant[again] = fixed.residues, fixed.constant
    return DiscreteModel(fit.poles, dt, residues, constant)


def passivity_grid(fit_frequency: np.ndarray, dt: float) -> np.ndarray:
    """Frequencies [Hz] where passivity is checked: the fit grid, 4000 points up to the
    Nyquist frequency and 200 log-spaced ones below the fit grid's lowest nonzero one."""
    f1 = float(fit_frequency[fit_frequency > 0].min())
    return np.union1d(
        np.union1d(fit_frequency, np.linspace(0.0, 0.5 / dt, 4002)[1:-1]),
        np.geomspace(1e-2 * f1, f1, 200),
    )


def _passive_discrete(freq, exact, poles, dt, weight, floor=None):
    """The discrete point models, re-weighted until passive: where ``Im H_d > 0`` on
    :func:`passivity_grid` (beyond ``PASSIVITY_TOLERANCE`` of the peak), rows
    ``Im H_d = 0`` are added with ``PASSIVITY_WEIGHT`` times the largest weight, up to
    ``PASSIVITY_ITERATIONS`` times (e.g. Gustavsen & Semlyen, Enforcing passivity for
    admittance matrices approximated by rational functions, IEEE Trans. Power Systems
    16, 2001, there by perturbation). Returns the model and the added frequencies and
    weights."""
    peak = np.max(np.abs(exact))
    dense = passivity_grid(freq, dt)
    zero = np.zeros(0)
    zero_w = np.zeros(0)
    columns = DiscreteColumnFit(freq, exact, poles, dt, weight)  # triangularised once
    model = _discrete_columns(freq, exact, poles, dt, weight, floor=floor, columns=columns)
    big = PASSIVITY_WEIGHT * float(np.max(weight))
    fractions = model.fractions(dense)  # every round's model has these poles
    for _ in range(PASSIVITY_ITERATIONS):
        im = np.max(model.from_fractions(fractions).imag, axis=1) / peak
        bad = im > PASSIVITY_TOLERANCE
        if not np.any(bad):
            break
        interior = np.r_[False, (im[1:-1] >= im[:-2]) & (im[1:-1] >= im[2:]), False]
        picks = dense[bad & interior] if np.any(bad & interior) else dense[bad]
        zero = np.union1d(zero, picks[:: max(1, picks.size // 40)])
        zero_w = np.full(zero.size, big)
        model = _discrete_columns(freq, exact, poles, dt, weight, zero, zero_w, floor, columns)
    return model, zero, zero_w


def passivity_violation(fit: TrackFit) -> float:
    """Largest ``Im H / max |H|`` of the fitted point receptances [-]: the continuous
    model on the fit band and the discrete kernel model from 0 to the Nyquist frequency;
    positive where the model would give energy back (a passive receptance has
    ``Re(i w H) >= 0``, i.e. ``Im H <= 0`` with ``exp(+i w t)``); 0 when passive."""
    peak = np.max(np.abs(fit.exact[fit.in_band]))
    dense = passivity_grid(fit.frequency, fit.discrete.dt)
    worst = max(np.max(fit.point(fit.band).imag), np.max(fit.discrete(dense).imag))
    return float(max(0.0, worst / peak))
