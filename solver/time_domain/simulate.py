"""Time-domain wheel/rail interaction: the entry point of the model chain (DESIGN §2.6).

``simulate(scenario, track, vehicle, progress)`` runs on the track model the chain built
(rigid base, on the ground, slab on the ground): its receptances, hysteretic loss
factors included, are fitted by a causal pole/residue model
(:mod:`solver.time_domain.causal_fit`), whose discrete kernels are the moving Green's
functions of the track (:mod:`solver.time_domain.moving`); it steps the vehicle exactly
(:mod:`solver.time_domain.vehicle_step`), solves the Hertz (or linearised) contact at
every step (:mod:`solver.time_domain.loop`) and returns the force and displacement
histories, the third-octave spectrum of the dynamic force and the summary numbers of
CONTRACT §3. The run starts from static equilibrium: the static loads have always been
moving along (their rail deflection is the static part of the convolution), the
vehicle rests on its static suspension deflection, and the contact carries the static
load. Position ``x`` of the leading wheel starts at 0 (at a sleeper for discrete
supports; ``-length/2`` from the slab centre for finite slabs).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from solver import bands
from solver.contact import linear_contact_stiffness, scenario_hertz_constant, static_compression
from solver.errors import ModelInputError, UnsupportedModel
from solver.interfaces import TrackModel, VehicleModel
from solver.quantities import quantity
from solver.result import Series, band_spectrum, frequency_axis, time_axis
from solver.scenario import Scenario
from solver.time_domain.causal_fit import (
    FIT_LIMIT,
    TrackFit,
    fit_track,
    hysteretic_receptance,
    one_blas_thread,
)
from solver.time_domain.green import truncation_error
from solver.time_domain.loop import (
    HERTZ,
    LINEAR,
    NORM,
    Problem,
    run_fast,
    static_rail_displacement,
)
from solver.time_domain.moving import TRANSFER_CAUSALITY, KernelFamily, fitted_kernel_family
from solver.time_domain.passivity import PassivityReport, enforce
from solver.time_domain.stability import (
    LOAD_MARGIN,
    kernel_nyquist_compliance,
    lowest_stable_rate,
    stability_margin,
    vehicle_nyquist_compliance,
)
from solver.time_domain.vehicle_step import equivalent_viscous, step_matrices
from solver.wheel_flat import flat_roughness

#: kernel phases over a sleeper bay (linear interpolation between them)
SLEEPER_BAY_PHASES = 8
#: spacing of the kernel positions along a finite slab [m] (linear interpolation between)
SLAB_POSITION_SPACING = 1.0
#: distance [m] run before the first wheel-flat impact when none is given
SETTLING_LENGTH = 3.0
#: a kernel is long enough when the envelope of its poles' terms is below this fraction
#: of its peak
KERNEL_TOLERANCE = 1e-3
#: kernel envelope left at the memory bound above which the run is refused
KERNEL_LIMIT = 0.05
#: most kernel values kept in memory (wheels^2 x positions x taps) [-]: 128 MB
MAX_KERNEL_VALUES = 2**24
#: fewest taps of a kernel
MIN_TAPS = 64
#: in-band error of the causal model frequency by frequency, against the point
#: receptance there, that a causal track's fit must reach (causal_fit.fit_track
#: ``local_tolerance``) [-]
LOCAL_TOLERANCE = 0.01
#: transfer receptances that place the poles too, at these fractions of the distance the
#: wheel travels over the kernel's length
TRANSFER_FRACTIONS = np.array([0.1, 0.25, 0.5, 1.0])
#: points per shortest rail wavelength of the distance grid of the moving kernels
POINTS_PER_WAVELENGTH = 10
#: the distance grid resolves rail waves up to this frequency [Hz] (or the Nyquist
#: frequency if lower); shorter waves are evaluated exactly over the first NEAR_TIME
WAVE_FREQUENCY = 6000.0
#: lags after an impulse evaluated exactly at their distances [s]
NEAR_TIME = 0.002

Progress = Callable[[float, str], None]


@dataclass
class TimeDomainResult:
    """Series (CONTRACT §3 names) and summary values of a time-domain run."""

    series: list[Series] = field(default_factory=list)
    summary: dict[str, Any] = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)


def _no_progress(fraction: float, message: str) -> None:
    return None


def shortest_wavelength(rail, frequency: float) -> float:
    """Shortest free-rail wavelength [m] at ``frequency`` [Hz] (Euler, shear, bar waves).

    Euler bending ``k = (m w^2 / EI)^(1/4)``; a Timoshenko rail's second branch tends to
    the shear wave ``w sqrt(m / kGA)`` and the rotary wave ``w sqrt(rho I / EI)``.
    """
    omega = 2.0 * np.pi * frequency
    k = (rail.mass_per_length * omega**2 / rail.bending_stiffness) ** 0.25
    if rail.shear_stiffness:
        k = max(k, omega * np.sqrt(rail.mass_per_length / rail.shear_stiffness))
    if rail.rotary_inertia:
        k = max(k, omega * np.sqrt(rail.rotary_inertia / rail.bending_stiffness))
    return 2.0 * np.pi / k


def _family_layout(
    scenario: Scenario, run_length: float, model: Any = None
) -> tuple[np.ndarray, float | None, float]:
    """Kernel load positions [m], their period [m] and the leading wheel's start [m].

    ``model`` the track model, when given: one that says it is continuous
    (``attrs["support"]``, e.g. a discrete track smeared on the ground) needs one
    position."""
    track = scenario.track
    if track.model == "slab_on_ground":
        half = 0.5 * track.slab_plate.length
        n_pos = int(np.ceil(2.0 * half / SLAB_POSITION_SPACING)) + 1
        return np.linspace(-half, half, n_pos), None, -0.5 * run_length
    smeared = getattr(model, "attrs", {}).get("support") == "continuous"
    if track.support == "discrete" and not smeared:
        a = track.sleeper_spacing
        return a * np.arange(SLEEPER_BAY_PHASES) / SLEEPER_BAY_PHASES, a, 0.0
    return np.zeros(1), None, 0.0


def phase_weights(x: np.ndarray, positions: np.ndarray, period: float | None):
    """Linear-interpolation indices and weights of positions ``x`` [m] in the family.

    Returns ``p1, p2`` (int) and ``w1, w2`` with ``w1 + w2 = 1``, same shape as ``x``.
    """
    x = np.asarray(x, dtype=float)
    n_pos = positions.size
    if n_pos == 1:
        zeros = np.zeros(x.shape, dtype=np.int64)
        return zeros, zeros, np.ones(x.shape), np.zeros(x.shape)
    if period is not None:
        u = np.mod(x - positions[0], period) / period * n_pos
        p1 = np.floor(u).astype(np.int64) % n_pos
        frac = u - np.floor(u)
        return p1, (p1 + 1) % n_pos, 1.0 - frac, frac
    u = np.interp(x, positions, np.arange(n_pos, dtype=float))
    p1 = np.minimum(np.floor(u).astype(np.int64), n_pos - 2)
    frac = u - p1
    return p1, p1 + 1, 1.0 - frac, frac


def kernel_length(fit: TrackFit, n_values: int) -> tuple[int, float]:
    """Taps [-] after which every kernel has decayed, from the poles of ``fit``: the
    smallest ``L`` with ``sum_k |c_k| |E_k|^(L-1) <= KERNEL_TOLERANCE max_m |h[m]|`` (the
    envelope of the discrete point models' terms, :class:`~.rational.DiscreteModel`),
    at most ``MAX_KERNEL_VALUES / n_values`` (``n_values`` = wheels^2 x positions);
    and the envelope left at the length used, over the peak [-]."""
    model = fit.discrete
    amp = np.max(np.abs(model.residues), axis=1)  # (n,)
    decay = np.abs(model.z_poles)
    peak = float(np.max(np.abs(model.taps(MIN_TAPS * 64))))
    cap = max(MIN_TAPS, MAX_KERNEL_VALUES // max(n_values, 1))

    def envelope(n: int) -> float:
        return float(np.sum(amp * decay ** (n - 1.0)))

    if envelope(cap) > KERNEL_TOLERANCE * peak:
        return cap, envelope(cap) / peak
    lo, hi = 1, cap
    while hi - lo > 1:
        mid = (lo + hi) // 2
        lo, hi = (lo, mid) if envelope(mid) <= KERNEL_TOLERANCE * peak else (mid, hi)
    n_taps = max(MIN_TAPS, hi)
    return n_taps, envelope(n_taps) / peak


def causal_kernels(
    track: TrackModel,
    scenario: Scenario,
    offsets: np.ndarray,
    dt: float,
    positions: np.ndarray,
    period: float | None,
    progress: Progress,
    contact_compliance: float = 0.0,
) -> tuple[TrackFit, KernelFamily, PassivityReport | None, float]:
    """The causal model of the track's receptances and its moving kernels.

    ``contact_compliance`` [m/N] the linearised contact's (the floor of the fit's
    frequency-wise error measure, :func:`~.causal_fit.local_error`).

    Returns the fit, the kernel family (several wheels: made passive,
    :func:`passive_family`), the passivity enforcement's report (``None`` for one
    wheel) and the kernel envelope left at the length used [-]."""
    progress(0.02, "causal fit of the track's receptances")
    # several wheels on a track with loss factors (causal damping model, or a hysteretic
    # receptance, TrackFit.hysteretic): the transfers
    # between the wheels place the poles too (one pole set for the whole matrix,
    # Gustavsen & Semlyen 1999), their kernels come from the fit, and the matrix is made
    # passive (passive_family); without loss factors, as before (inverse-FFT transfers)
    # unless those are not causal (TRANSFER_CAUSALITY), when the whole matrix is fitted
    damping = getattr(scenario.analysis, "damping", None)
    causal = bool(getattr(damping, "causal", False)) and bool(hysteretic_parts(scenario))
    multiport = offsets.size > 1 and causal
    every_lead = np.unique(np.abs(offsets[None, :] - offsets[:, None]))
    leads = every_lead if multiport else np.zeros(1)
    freq = scenario.analysis.frequencies
    # a causal receptance (the causal damping model; several wheels on a track without
    # a hysteretic loss angle) is fitted frequency by frequency too (fit_track's
    # local_tolerance); a hysteretic one cannot be (Bode), and keeps the bound against
    # the peak alone, as one wheel on a viscous track does (ballasted_flat_300kmh: 30
    # poles would become 60, its set-up 2.2 -> 4.9 s of CPU, for 2 kHz within 1 %)
    viscous = offsets.size > 1 and not hysteretic_receptance(track, positions[:1], freq, dt)
    local = LOCAL_TOLERANCE if causal or viscous else None
    args = (track, scenario, positions, dt, offsets.size**2 * positions.size)
    fit = None
    if offsets.size > 1 and not multiport and not viscous:
        # several wheels on a hysteretic receptance (its loss angle, read before any fit:
        # hysteretic_receptance): the whole matrix is fitted at once, without the fit of
        # the point receptances alone that only told TrackFit.hysteretic (the same
        # decision, from the same point receptances: checked below; the metro half car
        # on its hysteretic slab track: 1.7 s of CPU less; issue 15)
        fit, n_taps, tail = _pole_fit(*args, every_lead, None, contact_compliance)
        multiport = fit.hysteretic
        if not multiport:  # the two values disagree: as before, the point fit first
            fit = None
    if fit is None:
        fit, n_taps, tail = _pole_fit(*args, leads, local, contact_compliance)
        point = fit.exact  # the point receptances on the fit grid, for the refits
        if offsets.size > 1 and not multiport and fit.hysteretic:  # loss factors in the model
            multiport = True
            fit, n_taps, tail = _pole_fit(*args, every_lead, None, contact_compliance, point)
    f_wave = min(0.5 / dt, WAVE_FREQUENCY)
    dx = shortest_wavelength(scenario.track.rail, f_wave) / POINTS_PER_WAVELENGTH
    n_near = int(np.ceil(NEAR_TIME / dt))

    def family_of(fit: TrackFit, n_taps: int, fitted: bool) -> KernelFamily:
        progress(0.05, f"moving Green's functions, {n_taps} taps")
        return fitted_kernel_family(
            track, fit, offsets, scenario.speed, n_taps, dx, period=period, n_near=n_near,
            progress=lambda f: progress(0.05 + 0.25 * f, f"kernels, {n_taps} taps"),
            fitted_transfers=fitted, fallback=False,
        )  # fmt: skip

    family = family_of(fit, n_taps, multiport)
    if not multiport and family.causality > TRANSFER_CAUSALITY:
        # the inverse-FFT transfers are not causal (band limitation of a transfer whose
        # waves are still strong at the Nyquist frequency): their poles from the fit too
        multiport = True
        fit, n_taps, tail = _pole_fit(*args, every_lead, local, contact_compliance, point)
        family = family_of(fit, n_taps, True)
    passivity = None
    if multiport:
        progress(0.3, "passivity of the wheel-to-wheel kernels")
        family, passivity = passive_family(family, offsets, fit, scenario.speed > 0.0)
    return fit, family, passivity, tail


def _pole_fit(
    track: TrackModel, scenario: Scenario, positions: np.ndarray, dt: float, n_values: int,
    leads: np.ndarray, local: float | None, floor: float, point: np.ndarray | None = None,
) -> tuple[TrackFit, int, float]:  # fmt: skip
    """The causal fit (:func:`~.causal_fit.fit_track`) of the point receptances at
    ``positions`` and the transfers ``leads`` [m] apart, refitted at speed with the
    transfers the moving kernels read; its kernel length [taps] and the envelope left
    there (:func:`kernel_length`, ``n_values`` kernels); refused when the fit or the
    kernel's decay is beyond use. ``point``: the point receptances on the fit grid
    (:attr:`~.causal_fit.TrackFit.exact` of an earlier fit of the same track, grid and
    positions), evaluated once for every fit of them."""
    freq = scenario.analysis.frequencies
    fit = fit_track(track, positions, leads, freq, dt, local_tolerance=local,
                    local_floor=floor, exact=point)  # fmt: skip
    if fit.error > FIT_LIMIT:
        raise ModelInputError(_fit_failure(fit))
    n_taps, tail = kernel_length(fit, n_values)
    if scenario.speed > 0.0:  # the poles must hold the transfers the moving kernels read
        travel = scenario.speed * dt * n_taps * TRANSFER_FRACTIONS
        # the same point receptances as the first fit's
        fit = fit_track(track, positions, leads, freq, dt, min_poles=fit.point.n_poles,
                        distances=travel, local_tolerance=local, local_floor=floor,
                        exact=fit.exact)  # fmt: skip
        if fit.error > FIT_LIMIT:
            raise ModelInputError(_fit_failure(fit))
        n_taps, tail = kernel_length(fit, n_values)
    if tail > KERNEL_LIMIT:
        raise ModelInputError(
            f"the track's Green's function has not decayed within {n_taps * dt:.3g} s "
            f"({n_taps} taps, the memory bound of {MAX_KERNEL_VALUES:.3g} kernel values): "
            f"its slowest pole's term is still {tail:.2g} of its peak there; the track is "
            "(nearly) undamped"
        )
    return fit, n_taps, tail


def passive_family(
    family: KernelFamily, offsets: np.ndarray, fit: TrackFit, moving: bool = True,
    iterations: int | None = None,
) -> tuple[KernelFamily, PassivityReport]:  # fmt: skip
    """The kernel matrix of several wheels made passive (:func:`.passivity.enforce`)
    over the analysis band and above it (``moving``: not below the band, where the
    moving frame's quasi-static non-reciprocity, the loads' drag, is physical; at zero
    speed everywhere); refused (:class:`~solver.errors.ModelInputError`) when the
    enforcement does not get there, since the loop could then grow."""
    lead = offsets[None, :] - offsets[:, None]
    _, index = np.unique(np.round(lead, 9), return_inverse=True)
    in_band = fit.in_band
    peak = float(np.max(np.abs(fit.exact[in_band])))
    taps, report = enforce(
        family.taps, index.reshape(lead.shape), fit.poles, fit.discrete.dt, fit.frequency,
        fit.weight, in_band, peak, f_low=float(fit.band[0]) if moving else 0.0,
        iterations=iterations,
    )  # fmt: skip
    if not report.passive:
        raise ModelInputError(
            "time domain with several wheels: the matrix of the track's kernels between the "
            f"wheels is not passive (its admittance's Hermitian part has an eigenvalue "
            f"{report.before:.2g} of the point receptance's peak on the wrong side at "
            f"{report.worst_frequency:.4g} Hz) and the passivity enforcement (residue "
            f"perturbation, {report.iterations} rounds) left {report.after:.2g}: the "
            "coupled loop could grow without bound, so it is not run; the frequency-domain "
            "results stand"
        )
    return dataclasses.replace(family, taps=taps, truncation=truncation_error(taps)), report


def _fit_failure(fit: TrackFit) -> str:
    band = fit.band
    return (
        f"the time domain's causal model of the track's point receptance at x = "
        f"{fit.worst_position:g} m (its Green's function) misses it by "
        f"{100 * fit.error:.0f} % of its peak over {band[0]:g}-{band[-1]:g} Hz with "
        f"{fit.point.n_poles} stable poles (limit {100 * FIT_LIMIT:.0f} %): the receptance "
        "is not causal (check its time convention, exp(+i w t)) or too lightly damped to "
        "fit; the time-domain run is meaningless on it"
    )


def hysteretic_parts(scenario: Scenario) -> list[str]:
    """The track's and ground's parts with a loss factor (hysteretic damping)."""
    import dataclasses

    names = []
    for f in dataclasses.fields(scenario.track):
        part = getattr(scenario.track, f.name)
        if getattr(part, "loss_factor", 0.0):
            names.append(f"track.{f.name}")
    ground = scenario.ground
    if ground is not None and any(
        getattr(m, "shear_loss_factor", 0.0) for m in (*ground.layers, ground.halfspace)
    ):
        names.append("ground")
    return names


def fit_warning(fit: TrackFit, transfer_error: float, hysteretic: list[str]) -> str | None:
    """The warning when the causal model misses the track's receptance by more than the
    tolerance (CONTRACT §6.1 warnings): which receptance, the error, the cause that
    applies (``hysteretic`` the parts with loss factors)."""
    worst = max(fit.error, transfer_error)
    if worst <= fit.tolerance:
        return None
    band = fit.band
    which = (
        f"point receptance at x = {fit.worst_position:g} m"
        if fit.error >= transfer_error
        else "kernels between the wheels (changed to make them passive)"
    )
    if hysteretic or fit.hysteretic:
        parts = f" (constant loss factors: {', '.join(hysteretic)})" if hysteretic else ""
        cause = (
            f"hysteretic damping{parts} is not causal, and no causal model equals it over "
            "a wide band (Kramers-Kronig; by Bode's gain-phase relation a constant loss "
            "factor needs a stiffness that grows with frequency); analysis.damping.model "
            '"causal" gives both domains one causal model'
        )
    else:
        cause = "the receptance needs more poles than the fit allows"
    return (
        f"time domain: the causal model of the track's {which} misses it by "
        f"{100 * worst:.1f} % of its peak over {band[0]:g}-{band[-1]:g} Hz "
        f"({fit.point.n_poles} poles; bound {100 * fit.tolerance:g} %): {cause}; the time "
        "domain ran on the fitted model, so it differs from the frequency domain by about "
        "this much (summary time_domain.fit_max_error)"
    )


def local_fit_warning(fit: TrackFit) -> str | None:
    """The warning when a fit asked to meet the frequency-wise bound (a causal receptance,
    :func:`~.causal_fit.fit_track`'s ``local_tolerance``) still misses it with the most
    poles tried (CONTRACT §6.1 warnings)."""
    bound = fit.local_tolerance
    if bound is None or not fit.local_max_error > bound:
        return None
    band = fit.band
    return (
        f"time domain: the causal model of the track's receptances misses them by "
        f"{100 * fit.local_max_error:.1f} % of the point receptance (plus the contact "
        f"compliance) at some frequency in {band[0]:g}-{band[-1]:g} Hz with "
        f"{fit.point.n_poles} poles, the most tried (bound {100 * bound:g} %): the time "
        "domain differs from the frequency domain by about this much there (summary "
        "time_domain.fit_local_error)"
    )


def fit_series(fit: TrackFit, scenario: Scenario) -> Series:
    """``track.receptance.fit``: the continuous causal model of the point receptance at
    the first kernel position on the analysis grid [m/N], its poles [rad/s], residues
    [m/(N s)] and direct term [m/N] in ``attrs`` (``H(s) = d + sum r_k / (s - p_k)``,
    ``s = i w``, CONTRACT §1 ``exp(+i w t)``)."""
    f = scenario.analysis.frequencies
    model = fit.point.column(0)
    return Series(
        "track.receptance.fit", "spectrum", "receptance", "m/N", (frequency_axis(f),),
        model(f)[:, 0],
        attrs={
            "meaning": "causal pole/residue model of the track's point receptance that the "
            "time domain integrates: H(s) = d + sum_k r_k / (s - p_k), s = i 2 pi f",
            "load_position_m": float(fit.positions[0]),
            "poles_rad_s": [[float(p.real), float(p.imag)] for p in model.poles],
            "residues_m_per_N_s": [[float(r.real), float(r.imag)] for r in model.residues[:, 0]],
            "direct_term_m_per_N": float(model.constant[0]),
            "fit_max_error": float(fit.error),
        },
    )  # fmt: skip


def excitation(
    scenario: Scenario, x: np.ndarray, x_start: float
) -> tuple[np.ndarray, float | None]:
    """Combined roughness [m] (positive upwards) under each wheel at positions ``x`` [m].

    ``x`` (nw, N) the wheels' positions along the track, uniform in time. The roughness
    components (CONTRACT §2) are one realisation along the rail, generated on one grid of
    step ``v dt`` covering every wheel and read at each wheel's positions (linear
    interpolation, exact at the nodes), so that every wheel meets the same rail; a
    standing wheel (zero speed) meets none. The wheel flat is on the leading wheel, a
    negative dip once per revolution. Returns the roughness (nw, N) and the first impact
    position [m] (``None`` without a flat).
    """
    exc = scenario.excitation
    x = np.atleast_2d(x)
    r = np.zeros_like(x)
    step = x[0, 1] - x[0, 0] if x.shape[1] > 1 else 0.0
    if exc.roughness and step > 0.0:
        from solver.roughness import profile

        # one grid length N for every wheel (the realisation is a function of absolute
        # position for a given N, step and seed: roughness.profile), each wheel's grid
        # starting at its own first position, so that its positions are nodes: a wheel
        # a fraction of v dt off the leading wheel's grid would otherwise read the
        # roughness linearly interpolated, (k v dt)^2 / 8 low at mid-node (-4.7 % at
        # 10 samples per wavelength: 2 kHz at 20 kHz)
        n_grid = int(np.ceil((x.max() - x.min()) / step)) + 2
        for i in range(x.shape[0]):
            grid = x[i, 0] + step * np.arange(n_grid)
            r[i] = np.interp(x[i], grid, profile(exc.roughness, grid, exc.random_seed))
    first = None
    flat = exc.wheel_flat
    if flat is not None:
        first = flat.first_impact if flat.first_impact is not None else x_start + SETTLING_LENGTH
        r[0] += flat_roughness(
            x[0], flat.shape, flat.depth, scenario.vehicle.wheel_radius, first, flat.length
        )
    return r, first


def _vehicle_steps(vehicle: VehicleModel, dt: float):
    mats = vehicle.matrices()
    damping = np.asarray(mats.damping, dtype=float)
    note = "no hysteretic damping in the vehicle"
    if np.any(np.asarray(mats.loss_stiffness) != 0.0):
        c_eq, _ = equivalent_viscous(mats.mass, mats.stiffness, mats.loss_stiffness)
        damping = damping + c_eq
        note = (
            "vehicle hysteretic damping replaced by equivalent viscous damping at each "
            "vehicle mode's natural frequency (wheels free)"
        )
    stepped = step_matrices(mats.mass, damping, mats.stiffness, mats.contact_dofs, dt)
    return stepped, np.asarray(mats.static_loads, dtype=float), note


@dataclass
class Prepared:
    """A run set up: the :class:`~solver.time_domain.loop.Problem` and its context."""

    problem: Problem
    family: KernelFamily
    dt: float
    x: np.ndarray  # (nw, N) positions of the wheels [m]
    first_impact: float | None
    vehicle_note: str
    track_note: str
    norm: Any = None  # solver.contact_norm.setup.NormSetup with contact "norm"
    fit: TrackFit | None = None  # the causal model of the track's receptances
    transfer_error: float = 0.0  # in-band error of the wheel-to-wheel transfers [-]
    kernel_tail: float = 0.0  # kernel envelope left at the length used, over its peak
    warnings: list[str] = field(default_factory=list)
    passivity: PassivityReport | None = None  # several wheels: the kernels made passive


def _run_length(scenario: Scenario) -> tuple[float, int]:
    """Time step [s] and number of steps of the run (analysis.time_domain)."""
    td = scenario.analysis.time_domain
    v = float(scenario.speed)
    if not td.sample_rate:
        raise ModelInputError("analysis.time_domain.sample_rate is needed")
    if td.contact not in ("hertz", "linear", "norm"):
        raise UnsupportedModel(f"time-domain contact {td.contact!r}: hertz, linear or norm")
    dt = 1.0 / td.sample_rate
    if td.duration is not None:
        duration = float(td.duration)
    elif td.track_length is not None and v > 0.0:
        duration = td.track_length / v
    else:
        raise ModelInputError("analysis.time_domain needs duration, or track_length and speed")
    n_steps = int(round(duration / dt))
    if n_steps < 16:
        raise ModelInputError("the time-domain run is shorter than 16 time steps")
    return dt, n_steps


def check_stability(
    scenario: Scenario, track: TrackModel, vehicle: VehicleModel, stepped, family: KernelFamily,
    dt: float, c_h: float, p0: np.ndarray,
) -> float:  # fmt: skip
    """Refuse a sample rate at which the stepping grows at the Nyquist frequency
    (:mod:`.stability`), giving the lowest stable rate; returns the margin [-]."""
    contact = scenario.analysis.time_domain.contact
    load = float(np.max(p0)) * (1.0 if contact == "linear" else LOAD_MARGIN)
    k = float(linear_contact_stiffness(c_h, load))
    c_track = kernel_nyquist_compliance(family.taps)
    margin = stability_margin(vehicle_nyquist_compliance(stepped), c_track, k)
    if margin > 0.0:
        return margin
    # at other rates: the causal model of the point receptance refitted at each
    fs = 1.0 / dt
    x0 = family.positions[:1]
    band = scenario.analysis.frequencies

    def margin_at(rate: float) -> float:
        c_w = vehicle_nyquist_compliance(_vehicle_steps(vehicle, 1.0 / rate)[0])
        trial = fit_track(track, x0, np.zeros(1), band, 1.0 / rate)
        c_t = np.diag(np.full(p0.size, float(trial.discrete.nyquist()[0])))
        return stability_margin(c_w, c_t, k)

    lowest = lowest_stable_rate(margin_at, fs)
    advice = (
        f"the lowest stable rate is about {lowest:.3g} Hz"
        if lowest is not None
        else f"no rate up to {64 * fs:.3g} Hz is stable"
    )
    raise ModelInputError(
        f"analysis.time_domain.sample_rate {fs:.6g} Hz is too low for the contact "
        f"stiffness ({k:.3g} N/m at {load:.3g} N) against the wheel and the rail: the "
        f"time stepping is unstable (it grows at the Nyquist frequency, margin "
        f"{margin:.2g}); {advice}"
    )


def prepare(
    scenario: Scenario,
    track: TrackModel,
    vehicle: VehicleModel,
    progress: Progress | None = None,
) -> Prepared:
    """Causal model of the track, kernels, static state, excitation and vehicle steps."""
    progress = progress or _no_progress
    td = scenario.analysis.time_domain
    v = float(scenario.speed)
    dt, n_steps = _run_length(scenario)
    run_length = v * n_steps * dt

    stepped, p0, vehicle_note = _vehicle_steps(vehicle, dt)
    offsets = np.asarray(vehicle.wheel_offsets, dtype=float)
    c_h = scenario_hertz_constant(scenario)
    delta0 = static_compression(c_h, p0)
    k_lin = float(linear_contact_stiffness(c_h, p0[0]))

    positions, period, x_start = _family_layout(scenario, run_length, track)
    with one_blas_thread():
        fit, family, passivity, tail = causal_kernels(
            track, scenario, offsets, dt, positions, period, progress,
            1.0 / float(linear_contact_stiffness(c_h, float(np.max(p0)))),
        )  # fmt: skip
        check_stability(scenario, track, vehicle, stepped, family, dt, c_h, p0)
    transfer_error = 0.0 if passivity is None else passivity.change
    n_taps = family.taps.shape[-1]
    progress(0.3, "excitation and static state")

    x_all, (p1, p2, w1, w2), stat = _static_state(family, offsets, x_start, v * dt, n_steps, p0)
    now = slice(n_taps - 1, None)
    x = x_all[:, now]
    norm = None
    if td.contact == "norm":  # the roughness lines go to the contact grid (issue 12)
        from solver.contact_norm.setup import norm_setup, without_roughness

        norm = norm_setup(scenario, x, p0)
        delta0 = norm.delta0
        roughness, first_impact = excitation(without_roughness(scenario), x, x_start)
    else:
        roughness, first_impact = excitation(scenario, x, x_start)
    wheel_rest = stat[:, 0] + delta0 - roughness[:, 0]
    compliance = stepped.compliance
    h0_min = np.min(np.einsum("iipm->ip", family.taps[..., :1])) + np.min(np.diag(compliance))
    if h0_min <= 0.0:
        raise ModelInputError(
            "non-positive current-step compliance of the time domain's causal model of the "
            f"track's receptance (its Green's function at lag 0: {h0_min:.3g} m/N)"
        )

    problem = Problem(
        taps=family.taps,
        p1=np.ascontiguousarray(p1[:, now]),
        p2=np.ascontiguousarray(p2[:, now]),
        w1=np.ascontiguousarray(w1[:, now]),
        w2=np.ascontiguousarray(w2[:, now]),
        stat=np.ascontiguousarray(stat),
        wheel_rest=wheel_rest,
        roughness=roughness,
        phi=stepped.phi,
        g01=stepped.gamma0 - stepped.gamma1,
        g1=stepped.gamma1,
        contact_dofs=stepped.contact_dofs.astype(np.int64),
        wheel_compliance=compliance,
        contact={"hertz": HERTZ, "linear": LINEAR, "norm": NORM}[td.contact],
        hertz_constant=c_h,
        linear_stiffness=k_lin,
        static_loads=p0,
        delta0=delta0,
    )
    if norm is not None:
        problem.norm = norm.state.as_tuple()
    track_note, warnings = _track_note(scenario, fit, transfer_error, tail, n_taps, dt)
    return Prepared(
        problem, family, dt, x, first_impact, vehicle_note, track_note, norm, fit,
        transfer_error, tail, warnings, passivity,
    )  # fmt: skip


def _static_state(family: KernelFamily, offsets, x_start: float, step: float, n_steps: int, p0):
    """Where the wheels are, their kernel-position weights and the static rail state.

    Returns ``x_all`` (nw, L - 1 + N) [m], the wheels' positions over the kernel's
    history and the run (``step`` = v dt [m]); ``(p1, p2, w1, w2)`` the two bracketing
    kernel positions and their linear weights (:func:`phase_weights`); ``stat`` [m] the
    rail's static displacement under each wheel (:func:`static_rail_displacement`)."""
    n_taps = family.taps.shape[-1]
    nw = offsets.size
    steps = np.arange(-(n_taps - 1), n_steps)
    x_all = x_start - offsets[:, None] + step * steps[None, :]
    p1, p2, w1, w2 = phase_weights(x_all, family.positions, family.period)
    weights = np.zeros((nw, family.positions.size, steps.size))
    wheel, step_index = np.arange(nw)[:, None], np.arange(steps.size)[None, :]
    # p1 != p2 with several positions; with one, p1 = p2 = 0 and w2 = 0: w2 written
    # first, then w1 is the sum (what np.add.at gave, bit for bit)
    weights[wheel, p2, step_index] = w2
    weights[wheel, p1, step_index] += w1
    stat = static_rail_displacement(
        family.taps, weights, p0, family.static_correction, weights[:, :, n_taps - 1 :]
    )
    return x_all, (p1, p2, w1, w2), stat


def _track_note(scenario: Scenario, fit, transfer_error: float, tail: float, n_taps: int,
                dt: float):  # fmt: skip
    """The summary's note of the track model the time domain ran on, and its warnings
    (the fit's error; kernels cut at ``n_taps`` steps of ``dt`` [s] with ``tail`` of
    their peak left)."""
    note = (
        "the scenario's own track (hysteretic loss factors included) through a causal "
        f"pole/residue model of its receptances: {fit.point.n_poles} poles, in-band error "
        f"{100 * max(fit.error, transfer_error):.2g} % of the point receptance's peak"
    )
    warnings = []
    warning = fit_warning(fit, transfer_error, hysteretic_parts(scenario))
    if warning:
        warnings.append(warning)
    warning = local_fit_warning(fit)
    if warning:
        warnings.append(warning)
    if tail > KERNEL_TOLERANCE:
        warnings.append(
            f"the moving Green's functions were cut at {n_taps * dt:.3g} s ({n_taps} taps, "
            f"the memory bound of {MAX_KERNEL_VALUES:.3g} kernel values): the slowest "
            f"pole's term is still {tail:.1e} of the kernel's peak there"
        )
    return note, warnings


def simulate(
    scenario: Scenario,
    track: TrackModel,
    vehicle: VehicleModel,
    progress: Progress | None = None,
) -> TimeDomainResult:
    """Time-domain wheel/rail interaction of ``scenario`` (CONTRACT §3 series and summary).

    ``track`` a :class:`~solver.interfaces.TrackModel`, ``vehicle`` a
    :class:`~solver.interfaces.VehicleModel` with ``matrices()``; ``progress(fraction,
    message)`` is called during the run.
    """
    progress = progress or _no_progress
    prep = prepare(scenario, track, vehicle, progress)
    problem, dt, fit = prep.problem, prep.dt, prep.fit
    n_steps, nw, p0 = problem.n_steps, problem.n_wheels, problem.static_loads
    assert fit is not None
    hist = run_fast(problem, progress=lambda f, m: progress(0.3 + 0.65 * f, m))
    progress(0.96, "time-domain series")

    t = dt * np.arange(n_steps)
    total = hist.force + p0[:, None]
    result = TimeDomainResult()
    result.series += _history_series(hist, total, dt)
    spectrum = dynamic_force_bands(hist.force[0], dt, scenario)
    if spectrum is not None:
        result.series.append(spectrum)
    result.summary.update(_summary(prep, hist, total))
    result.series.append(fit_series(fit, scenario))
    warnings = list(prep.warnings)
    if hist.newton_failures:
        warnings.append(f"{hist.newton_failures} contact solutions did not converge")
    if warnings:
        result.summary["time_domain_warning"] = "; ".join(warnings)
        result.warnings.extend(warnings)
    for i in range(1, nw):
        result.summary[f"contact_force_max_N.wheel{i + 1}"] = float(total[i].max())
        result.summary[f"contact_force_min_N.wheel{i + 1}"] = float(total[i].min())
    if prep.first_impact is not None:
        result.summary["wheel_flat_first_impact_m"] = float(prep.first_impact)
    from solver.contact_norm.report import roughness_used

    roughness_used(result, prep, t, scenario)  # the roughness the contact saw (issue 12)
    static_rail = float(np.max(problem.stat[0]))
    if static_rail > 0.0:  # the rail displacement's dynamic amplification (issue 12)
        result.summary["rail_displacement_dynamic_amplification_factor"] = float(
            np.max(hist.rail[0]) / static_rail
        )
    progress(1.0, "time domain done")
    return result


def _history_series(hist, total: np.ndarray, dt: float) -> list[Series]:
    """Each wheel's contact force [N] (static included), wheel and rail displacement [m]
    histories; the second wheel's names end in ``.wheel2`` and so on."""
    axis = (time_axis(dt * np.arange(total.shape[1])),)
    out = []
    for i in range(total.shape[0]):
        suffix = "" if i == 0 else f".wheel{i + 1}"
        out += [
            Series(f"contact_force.time{suffix}", "time_history", "force", "N", axis, total[i],
                   sample_rate=1.0 / dt),
            Series(
                f"wheel.displacement.time{suffix}", "time_history", "displacement", "m",
                axis, hist.wheel[i], sample_rate=1.0 / dt,
            ),
            Series(
                f"rail.displacement.time{suffix}", "time_history", "displacement", "m",
                axis, hist.rail[i], sample_rate=1.0 / dt,
            ),
        ]  # fmt: skip
    return out


def _summary(prep: Prepared, hist, total: np.ndarray) -> dict[str, Any]:
    """The run's summary keys (CONTRACT §3): the first wheel's force extremes and
    amplification, the kernels, the causal fit and its passivity enforcement."""
    family, fit, dt = prep.family, prep.fit, prep.dt
    assert fit is not None
    n_taps, nw = family.taps.shape[-1], total.shape[0]
    f_max, f_min = float(total[0].max()), float(total[0].min())
    summary: dict[str, Any] = {
        "contact_force_max_N": f_max,
        "contact_force_min_N": f_min,
        "loss_of_contact": bool(np.any(total <= 0.0)),
        "dynamic_amplification_factor": f_max / float(prep.problem.static_loads[0]),
        "time_domain_steps": prep.problem.n_steps,
        "time_domain_green_function_length_s": n_taps * dt,
        "time_domain_green_function_truncation": family.truncation,
        "time_domain_kernel_positions": int(family.positions.size),
        "time_domain_vehicle_damping": prep.vehicle_note,
        "time_domain_track_damping": prep.track_note,
        "time_domain_newton_failures": hist.newton_failures,
        "time_domain.fit_max_error": float(max(fit.error, prep.transfer_error)),
        "time_domain.fit_point_error": float(fit.error),
        "time_domain.fit_poles": int(fit.point.n_poles),
        "time_domain.kernel_length_s": n_taps * dt,
    }
    if fit.local_tolerance is not None:
        summary["time_domain.fit_local_error"] = float(fit.local_max_error)
    if nw > 1:
        summary["time_domain.transfer_kernel_causality"] = family.causality
    if prep.passivity is not None:
        report = prep.passivity
        summary |= {
            "time_domain.passivity_violation_before": report.before,
            "time_domain.passivity_violation": report.after,
            "time_domain.passivity_change": report.change,
            "time_domain.passivity_iterations": report.iterations,
            "time_domain.passivity_cpu_s": report.cpu_s,
        }
    return summary


def dynamic_force_bands(force: np.ndarray, dt: float, scenario: Scenario) -> Series | None:
    """Third-octave spectrum [dB re 1 N] of a dynamic force history [N] (Hann periodogram).

    Bands whose centres lie in the analysis band and below the Nyquist frequency; each
    band level is ``10 log10`` of the mean-square force in the band (``solver.bands``).
    """
    fs = 1.0 / dt
    freq, psd = bands.periodogram(force, fs, "hann")
    a = scenario.analysis
    f_lo = max(a.frequency_min, 2.0 * freq[1])
    f_hi = min(a.frequency_max, 0.4 * fs)
    if f_hi <= f_lo:
        return None
    index = bands.bands_covering(f_lo, f_hi)
    power = bands.band_power(freq, psd, index)
    return band_spectrum("contact_force.dynamic.third_octave", quantity("force"), index, power)
