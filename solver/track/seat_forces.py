"""Pad and sleeper forces at one rail seat under a moving wheel (issue 12).

A post-processing of a time-domain run: given the contact force ``P(t)`` of a wheel at
``x(t) = x_0 + v t`` on a linear track, the force in the pad of rail seat ``n`` (at
``x_n = n L``) and the force that seat's sleeper puts on the layer below are

    F(t) = int P(tau) h(t - tau; x(tau)) d tau,                                      (1)

with ``h(., x)`` the impulse response of that force to a unit rail force at ``x``: the
inverse Fourier transform of the seat reaction ``R_n(w; x)`` of the exact lattice
(:mod:`solver.track.periodic`: ``R_m = sum_l r+_l lambda_l^(m-1)`` for ``m >= 1``,
``sum_l r-_l lambda_l^(-m)`` for ``m <= 0``, seats counted from the load's bay) and,
for the sleeper, ``F_s = R_n + m_s w^2 w_s`` (the sleeper's equation of motion) with
the sleeper displacement ``w_s = w_rail(x_n) - R_n / k_p`` (the pad's). Written over
frequency, (1) is ``F(w) = sum_p R(w; x_p) U_p(w)``: the force samples are shared
between the two nearest positions ``x_p`` of a grid (linear weights, ``GRID_PER_BAY``
per bay), ``U_p`` the Fourier transform of the share of position ``p``; so the lattice
is solved at a few hundred positions instead of at every time step.

The positions of one sleeper bay are loaded only while the wheel crosses that bay, a
burst of ``L / (v dt)`` samples, so (1) is evaluated bay by bay as an FFT convolution
with overlap-add (:func:`seat_force_blocks`): each bay's shares are transformed over a
block that holds the burst, ``PRE_SHARE TAIL`` seconds before it and ``TAIL`` seconds
after it (the responses' decay), multiplied by the bay's reactions and transformed
back into its place in the histories. The block is set by the longest burst, not by
the run, so the lattice is solved on a frequency grid that many times coarser and the
transforms are that many times shorter than one circular window over the whole run
(:func:`seat_force_spectra`, the plain reference; both are circular convolutions that
agree while the responses decay within their windows). A phase's share is only the
samples of the wheel's two grid steps round it (~23 at 300 km/h and 50 kHz, in a block
of 2^15): its spectrum on the block's grid is summed directly over that window
(:func:`_direct_spectra`, one matrix product for all phases, to round-off the FFT's),
not by an FFT of the whole block; every bay's sums over its phases (and on slabs its rail
sums at the seat) are done together, a chunk of bins at a time (:func:`_batched_spectra`).

The track is the scenario's own (:func:`solver.track.build_track` of ``scenario.track``,
its loss factors under ``analysis.damping``, hysteretic or causal), the model of the
frequency domain's receptances and seat reactions; the time domain's contact force
came from a causal fit of the same track (:mod:`solver.time_domain.causal_fit`). (1)
is a post-process of a finite record, not a step of the loop, so it need not be
causal: it is the frequency-domain transfer ``R(w; x)`` applied to the record padded
with zeros (and, before the run, the static loads), i.e. the frequency-domain model's
own response to that record, and a steady sinusoid gives ``R(w; x)`` times it
(tests/test_seat_forces_chain.py). Hysteretic damping (``1 + i eta sgn w``) makes
``h`` acausal (Crandall 1970): a ``1 / t`` spread before and after each load; the
room before each burst keeps the part before it within the window.

Only the loads within ``min(MAX_BAYS, static seats)`` bays of the seat are counted.
On slab tracks the Floquet multipliers stay near 1 (0.93-0.985 per bay from 100 Hz to
20 kHz on slab_track_flat_300kmh), so the bays beyond still count: the run estimates
what they would add (:func:`truncation_tail`, eq. (2): from the outermost bays'
transfers, the multipliers and the force beyond, no further lattice solutions) and
reports the estimated change of the histories' third-octave levels in the summary
(``track_seat_forces.truncation_dB``, ``.truncation_rms_dB``, ``.bays_counted``) and,
above :data:`TRUNCATION_WARNING_DB`, a warning. Measured on the shared scenarios
(benchmarks/seat_bays_convergence.py, 30 bays against every bay the run loads): peaks
and the dynamic amplification factor move by < 1e-7, the rms by 0.0025 dB (slab) and
0.0018 dB (ballasted), the band levels by up to 0.24 dB (pad) and 0.57 dB (sleeper,
1.25 kHz; 0.92 dB in the 10 kHz band, 21 dB re 1 N) on the slab, 0.087 dB on the
ballasted track; estimated 0.31 / 0.75 dB and 0.12 dB. The estimate costs two more
phase-spectra sets and a coarse sum over the bays beyond: +0.04 s (slab, 1.09 s),
+0.035 s (ballasted) and +0.066 s (ballasted over 333 m, 0.37 s) per wheel.

This module does not touch the time-domain loop (:mod:`solver.time_domain`): it
reads its contact force. :func:`time_domain_seat_forces`, called by the model chain
after the time domain, adds the series and summary values to the run's result.
Units SI: forces [N], positions [m], times [s].
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from solver.result import Series, time_axis
from solver.scenario import Spring
from solver.track.discrete import DiscreteTrack

#: grid positions per sleeper bay for the load positions (linear interpolation)
GRID_PER_BAY = 32
#: time the impulse responses are given to decay after the run [s]
TAIL = 0.25
#: bays either side of the seat whose loads are counted (at most)
MAX_BAYS = 30
#: room before a bay's burst in its block, a share of TAIL (the acausal precursors)
PRE_SHARE = 0.25
BLOCK_GROWTH = 2.0


def seat_reactions(
    track: DiscreteTrack, frequency: np.ndarray, x_load: np.ndarray, seat: int
) -> np.ndarray:
    """Pad force at rail seat ``seat`` [N] per unit rail force at ``x_load`` [m], (nf, nl).

    ``frequency`` [Hz] (nf,), 0 allowed (the static lattice solution).
    """
    f = np.atleast_1d(np.asarray(frequency, dtype=float))
    x = np.atleast_1d(np.asarray(x_load, dtype=float))
    spacing = track.spacing
    bay = np.floor(x / spacing)
    zeta = x - bay * spacing
    m = seat - bay  # the seat counted from the load's bay (seat 0 left of the load)
    out = np.zeros((f.size, x.size), complex)
    dyn = np.flatnonzero(f > 0)
    if dyn.size:
        lat = track.lattice(f[dyn])
        r_plus, r_minus = lat.amplitudes(zeta)  # (nf, J, nl)
        lam = lat.lam[:, :, None]
        right = np.sum(r_plus * lam ** np.maximum(m - 1, 0)[None, None, :], axis=1)
        left = np.sum(r_minus * lam ** np.maximum(-m, 0)[None, None, :], axis=1)
        out[dyn] = np.where(m >= 1, right, left)
    if np.any(f == 0):
        out[f == 0] = _static_reactions(track, zeta, m)
    return out


def _static_reactions(track: DiscreteTrack, zeta: np.ndarray, m: np.ndarray) -> np.ndarray:
    """Static pad force at the seat ``m`` seats from each load's bay per unit load at
    ``zeta`` [m] in the bay (the exact static lattice, seats ``-N..N``; 0 beyond them),
    (nl,): one solution per distinct phase (the loads of every bay share them)."""
    phases, which = np.unique(zeta, return_inverse=True)
    sols = [track._static_solution(float(z)) for z in phases]
    n_seats = sols[0][0].size
    reac = np.stack([sol[1] for sol in sols])  # (phases, seats)
    k = m.astype(np.int64) + (n_seats - 1) // 2
    inside = (k >= 0) & (k < n_seats)
    return np.where(inside, reac[which.ravel(), np.clip(k, 0, n_seats - 1)], 0.0)


def sleeper_forces(
    track: DiscreteTrack, frequency: np.ndarray, x_load: np.ndarray, seat: int
) -> tuple[np.ndarray, np.ndarray]:
    """Pad force and the sleeper's force on the layer below, per unit rail force, (nf, nl).

    ``F_s = R + m_s w^2 (w_rail(x_n) - R / k_p)`` (module docstring); without a sleeper
    (rigid base) the pad force itself.
    """
    f = np.atleast_1d(np.asarray(frequency, dtype=float))
    x = np.atleast_1d(np.asarray(x_load, dtype=float))
    pad = seat_reactions(track, f, x, seat)
    mass = track.layers.sleeper_mass
    if mass == 0.0:
        return pad, pad
    omega = 2 * np.pi * f
    kp = track.layers.pad.complex_stiffness(omega) + 0j * omega
    rail = track.transfer_receptances(f, x, np.array([seat * track.spacing]))[:, :, 0]
    w_s = rail - pad / kp[:, None]
    return pad, pad + mass * (omega**2)[:, None] * w_s


def window_length(n: int, dt: float) -> int:
    """FFT length of the circular window: the run plus :data:`TAIL`, a power of 2."""
    return int(2 ** np.ceil(np.log2(n + TAIL / dt)))


def is_local(track: DiscreteTrack) -> bool:
    """Whether each seat's support is its own (no slab or continuum coupling the seats)."""
    return track.continuum is None and track.track.model in ("rigid_base", "ballasted")


def sleeper_ratio(track: DiscreteTrack, omega: np.ndarray) -> np.ndarray:
    """Local supports: sleeper force per pad force, ``k_b / (k_b - m_s w^2)``, (nf,).

    The sleeper (mass ``m_s``) on the ballast and the layers below it (dynamic
    stiffness ``k_b``, :func:`solver.track.support.ballast_stiffness`) passes on this
    share of its pad's force; 1 without a sleeper.
    """
    from solver.track.support import ballast_stiffness

    omega = np.asarray(omega, dtype=float)
    lay = track.layers
    if lay.ballast is None or lay.sleeper_mass == 0.0:
        return np.ones(omega.shape, complex)
    kb = ballast_stiffness(lay, omega)
    return kb / (kb - lay.sleeper_mass * omega**2)


def seat_force_spectra(
    track: DiscreteTrack,
    force: np.ndarray,
    dt: float,
    speed: float,
    x_start: float,
    seat: int,
    grid_per_bay: int = GRID_PER_BAY,
    n_fft: int | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(frequency [Hz], pad, sleeper)``: the Fourier transforms [N s] of (1) at ``seat``.

    The plain reference of :func:`seat_force_blocks`: one circular window of ``n_fft``
    samples (default :func:`window_length`) over the whole run, so that the histories
    are ``irfft(., n_fft)[:N]``; arguments as :func:`seat_force_histories`. Spectra of
    several wheels (same window) add.

    The grid positions share ``grid_per_bay`` phases ``zeta_j`` in the bay: the lattice's
    Floquet amplitudes ``r+-(zeta_j)`` are solved once per phase and a position ``m``
    bays away weighs them with ``lambda^(m-1)`` or ``lambda^-m`` (module docstring), one
    power per bay. On local supports the sleeper force is the pad force times
    :func:`sleeper_ratio`; on slabs and continuum layers (seats coupled) it needs the rail
    displacement at the seat per load at each position: by reciprocity (the receptance
    is symmetric, Maxwell-Betti) the rail's response along the grid to a load at the
    seat, one lattice solution for all positions.
    """
    force = np.asarray(force, dtype=float)
    n = force.size
    spacing = track.spacing
    x = x_start + speed * dt * np.arange(n)
    reach = min(MAX_BAYS, track.static_seats()) * spacing
    xc = seat * spacing
    near = np.abs(x - xc) <= reach
    n_fft = window_length(n, dt) if n_fft is None else int(n_fft)
    freq = np.fft.rfftfreq(n_fft, dt)
    pad_w = np.zeros(freq.size, complex)
    sleeper_w = np.zeros(freq.size, complex)
    if not near.any():
        return freq, pad_w, sleeper_w
    step = spacing / grid_per_bay
    lo = int(np.floor(max(x[near].min(), xc - reach) / step))
    hi = int(np.ceil(min(x[near].max(), xc + reach) / step))
    hi = max(hi, lo + 1)
    u = x[near] / step - lo
    i0 = np.clip(np.floor(u).astype(int), 0, hi - lo - 1)
    w1 = u - i0
    idx = np.flatnonzero(near)
    f_near = force[near]
    i1 = i0 + 1
    dyn = freq > 0
    lat = track.lattice(freq[dyn])
    rp, rm = lat.amplitudes(step * np.arange(grid_per_bay))  # (nfd, J, phases)
    log_lam = np.log(lat.lam)
    local = is_local(track)
    if not local:  # the rail at the seat by reciprocity: the seat's load, read at x
        rp0, rm0 = lat.amplitudes(np.zeros(1))
        omega = 2 * np.pi * freq
        kp = track.layers.pad.complex_stiffness(omega) + 0j * omega
    for bay in range(lo // grid_per_bay, hi // grid_per_bay + 1):
        k = np.arange(bay * grid_per_bay, (bay + 1) * grid_per_bay)
        keep = (k >= lo) & (k <= hi)
        rows = k[keep] - lo
        shares = np.zeros((rows.size, n_fft))  # each position's share of the force
        for near_row, weight in ((i0, 1 - w1), (i1, w1)):
            sel = (near_row >= rows[0]) & (near_row <= rows[-1])
            np.add.at(shares, (near_row[sel] - rows[0], idx[sel]), f_near[sel] * weight[sel])
        if not shares.any():
            continue
        spec = np.fft.rfft(shares, axis=1).T  # (nf, positions)
        m = seat - bay
        coef = (rp if m >= 1 else rm)[:, :, keep]
        power = np.exp((m - 1 if m >= 1 else -m) * log_lam)
        reac = np.empty((freq.size, rows.size), complex)
        reac[dyn] = np.einsum("fjp,fj->fp", coef, power)
        if not dyn.all():
            reac[~dyn] = seat_reactions(track, np.zeros(1), step * k[keep], seat)
        pad_w += np.einsum("fp,fp->f", reac, spec)
        if not local:  # F_s = R + m_s w^2 (w_rail(x_n) - R / k_p)
            x_rel = (step * k[keep] - xc)[None, :]
            rail = np.empty((freq.size, rows.size), complex)
            rail[dyn] = lat.rail_responses(np.zeros(1), x_rel, rp0, rm0)[:, 0]
            if not dyn.all():
                rail[~dyn] = track.static_receptance(0.0, x_rel[0])
            w_s = rail - reac / kp[:, None]
            sleeper = reac + track.layers.sleeper_mass * (omega**2)[:, None] * w_s
            sleeper_w += np.einsum("fp,fp->f", sleeper, spec)
    if local:
        sleeper_w = pad_w * sleeper_ratio(track, 2 * np.pi * freq)
    return freq, pad_w, sleeper_w


def seat_force_histories(
    track: DiscreteTrack,
    force: np.ndarray,
    dt: float,
    speed: float,
    x_start: float,
    seat: int,
    grid_per_bay: int = GRID_PER_BAY,
) -> tuple[np.ndarray, np.ndarray]:
    """Pad and sleeper force histories [N] at rail seat ``seat`` under a moving wheel.

    ``force`` (N,) the contact force [N] at times ``k dt`` [s]; the wheel at
    ``x_start + speed t`` [m]. Returns two (N,) arrays. Loads farther than
    ``min(MAX_BAYS, static seats)`` bays from the seat are not counted. By bays
    (:func:`seat_force_blocks`).
    """
    pad, sleeper, _ = seat_force_blocks(track, force, dt, speed, x_start, seat, grid_per_bay)
    return pad, sleeper


def circular_seat_force_histories(
    track: DiscreteTrack,
    force: np.ndarray,
    dt: float,
    speed: float,
    x_start: float,
    seat: int,
    grid_per_bay: int = GRID_PER_BAY,
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`seat_force_histories` by the plain reference (:func:`seat_force_spectra`)."""
    n = np.asarray(force).size
    n_fft = window_length(n, dt)
    _, pad_w, sleeper_w = seat_force_spectra(
        track, force, dt, speed, x_start, seat, grid_per_bay, n_fft
    )
    return np.fft.irfft(pad_w, n_fft)[:n], np.fft.irfft(sleeper_w, n_fft)[:n]


def seat_force_blocks(
    track: DiscreteTrack,
    force: np.ndarray,
    dt: float,
    speed: float,
    x_start: float,
    seat: int,
    grid_per_bay: int = GRID_PER_BAY,
    transmission=None,
    transfers: dict | None = None,
    tail: dict | None = None,
    tail_static: float = 0.0,
) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """Pad, sleeper and base force histories [N] at ``seat``: (1) by overlap-add per bay.

    Arguments as :func:`seat_force_histories`; ``transmission`` an optional function of
    the angular frequency [rad/s] (nf,) giving the base force per sleeper force (e.g.
    :func:`solver.track.layers.stack_transmission`), whose history is the third result
    (else ``None``). Each bay's share of the force is a burst of samples: its block
    spans the burst, ``PRE_SHARE TAIL`` before and ``TAIL`` after it, and is
    ``BLOCK_GROWTH`` times longer (rounded up to a power of 2; one length for all
    bays, the longest burst's), so that the kernels' ringing beyond ``TAIL`` (band
    limitation) wraps as far away as in one window over the run. The lattice and its
    Floquet amplitudes at the ``grid_per_bay`` phases are computed once on that
    block's frequency grid. A bay ``m`` bays from the seat weighs its phases'
    transforms ``U_q`` with ``sum_q r_jq U_q`` per Floquet wave ``j`` and then with
    ``lambda_j^(m-1)`` (``m >= 1``) or ``lambda_j^-m`` (module docstring); the slab's
    sleeper force, ``F_s = (1 - m_s w^2 / k_p) R + m_s w^2 w_rail(x_n)``, takes the rail
    at the seat by reciprocity from :func:`_rail_at_seat`. ``transfers``: a dict kept
    by the caller over several calls on one track (the wheels of a vehicle), in which
    the track's terms on each block grid (:func:`_block_transfers`, ``transmission``
    the same in every call) are computed once. ``tail``: a dict into which the estimate
    of the loads not counted (beyond the reach, :func:`truncation_tail`) is added, the
    histories unchanged; ``tail_static`` [N] the static load (its steady part, which
    sends no waves beyond the influence line, taken out of the estimate).
    """
    force = np.asarray(force, dtype=float)
    n = force.size
    spacing = track.spacing
    x = x_start + speed * dt * np.arange(n)
    reach = min(MAX_BAYS, track.static_seats()) * spacing
    xc = seat * spacing
    near = np.abs(x - xc) <= reach
    outs = [np.zeros(n), np.zeros(n)] + ([np.zeros(n)] if transmission is not None else [])
    if not near.any():
        return outs[0], outs[1], (outs[2] if transmission is not None else None)
    step = spacing / grid_per_bay
    lo = int(np.floor(max(x[near].min(), xc - reach) / step))
    hi = max(int(np.ceil(min(x[near].max(), xc + reach) / step)), lo + 1)
    idx = np.flatnonzero(near)
    parts = _grid_shares(x[near] / step - lo, force[near], lo, hi, grid_per_bay)
    b_lo, first, last = _bursts(parts, idx, n)
    pre = int(np.ceil(PRE_SHARE * TAIL / dt))
    longest = int(np.max(last - first + 1))
    m_fft = int(2 ** np.ceil(np.log2(BLOCK_GROWTH * (longest + pre + TAIL / dt))))
    key = (m_fft, dt, grid_per_bay)
    if transfers is None or key not in transfers:
        got = _block_transfers(track, m_fft, dt, grid_per_bay, transmission)
        if transfers is not None:
            transfers[key] = got
    else:
        got = transfers[key]
    freq, coefs, lam, local, extra, base = got
    # rfftfreq starts at 0 Hz and rises: the dynamic bins are a slice (views of each
    # bay's spectra, not boolean-mask copies of them)
    dyn, zero = slice(1, None), slice(0, 1)
    if local:
        ratio = extra
    else:
        rail_sums, kp, mass_w2, rail_terms = extra
    static = seat_reactions(track, np.zeros(1), step * np.arange(lo, hi + 1), seat)[0]
    # the multipliers' powers lambda^e, e = 0, 1, ... (one product more per bay
    # distance; e ulps of round-off, as exp(e log lambda) has)
    powers = [np.ones_like(lam)]
    # one set of buffers for every bay: the shares (written and cleared), their spectra
    # and the products of the sum over the phases (no new 8 MB of spectra per bay)
    work = np.zeros(grid_per_bay * m_fft)
    spec = np.empty((grid_per_bay, freq.size), complex)
    # the phases' spectra by direct sums over their windows (short bursts) or by FFT
    direct = _direct_plan(parts, idx, b_lo, first - pre, m_fft, grid_per_bay, transfers)
    # with direct sums, every bay's pad force (and on slabs its rail sums at the seat) at
    # once, a chunk of bins at a time (_batched_spectra); else bay by bay
    batched = direct is not None
    waves, term = np.empty_like(lam), np.empty_like(lam)
    n_reach = int(round(reach / spacing))
    edges = {seat - n_reach: None, seat + n_reach - 1: None}  # the outermost whole bays
    edge_spec: dict[int, list[np.ndarray]] = {}
    loaded = np.flatnonzero(last >= 0)
    if direct is not None and batched:
        bay_ms = seat - (loaded + b_lo)
        windows = [_bay_windows(parts, int(b + b_lo), idx - (int(first[b]) - pre), direct)
                   for b in loaded]  # fmt: skip
        bay_pads, bay_dc, bay_rails = _batched_spectra(
            windows, np.where(bay_ms >= 1, bay_ms - 1, -bay_ms), bay_ms >= 1, direct,
            coefs, lam, None if local else rail_terms,
        )  # fmt: skip
    for i, b in enumerate(loaded):
        bay = int(b + b_lo)
        w0 = int(first[b]) - pre  # the block's first sample
        m = seat - bay
        if batched:
            pad_w = bay_pads[i]
            pad_w[zero] = _static_share(static, bay_dc[i][:, None], bay * grid_per_bay - lo)
        else:
            if direct is None:  # (phases, nf)
                _phase_spectra(parts, bay, idx - w0, m_fft, grid_per_bay, work, spec)
            else:
                _direct_spectra(parts, bay, idx - w0, direct, spec)
            coef = coefs[0] if m >= 1 else coefs[1]
            e = m - 1 if m >= 1 else -m  # lambda^(m-1) or lambda^-m, (J, nfd)
            while len(powers) <= e:
                powers.append(powers[-1] * lam)
            power = powers[e]
            pad_w = np.empty(freq.size, complex)
            np.multiply(coef[0], spec[0, dyn], out=waves)  # sum_q r_jq U_q (not einsum's)
            for q in range(1, spec.shape[0]):
                waves += np.multiply(coef[q], spec[q, dyn], out=term)
            pad_w[dyn] = np.einsum("jf,jf->f", power, waves)
            pad_w[zero] = _static_share(static, spec[:, zero], bay * grid_per_bay - lo)
        if local:
            sleeper_w = pad_w * ratio
        else:  # F_s = (1 - m_s w^2 / k_p) R + m_s w^2 w_rail(x_n)
            if batched:
                rail = bay_rails[i]
            else:
                rail = np.zeros(freq.size, complex)
                rail[dyn] = rail_sums(bay - seat, spec[:, dyn])
            sleeper_w = (1.0 - mass_w2 / kp) * pad_w + mass_w2 * rail
        specs = [pad_w, sleeper_w] + ([sleeper_w * base] if base is not None else [])
        if tail is not None and bay in edges:  # its seat forces for the estimate (2)
            edge_spec[bay] = specs
        blocks = np.fft.irfft(np.stack(specs), m_fft, axis=1)
        a, e = max(w0, 0), min(w0 + m_fft, n)
        for out, block in zip(outs, blocks, strict=True):
            out[a:e] += block[a - w0 : e - w0]
    if tail is None:
        return outs[0], outs[1], (outs[2] if transmission is not None else None)
    # the outermost bays' own terms for the estimate of the bays beyond (2): their
    # phases' transfers wave by wave and the seat's response to the steady (static)
    # load and to the rest of the force there
    steady = _grid_shares(x[near] / step - lo, np.full(idx.size, tail_static), lo, hi,
                          grid_per_bay)  # fmt: skip
    s_c = slice(TAIL_DECIMATION - 1, None, TAIL_DECIMATION)  # the rest's coarse grid
    for bay in edges:
        if bay not in edge_spec:
            continue
        w0 = int(first[bay - b_lo]) - pre
        if direct is None:
            u_st = _phase_spectra(steady, bay, idx - w0, m_fft, grid_per_bay)[:, dyn]
        else:
            u_st = _direct_spectra(steady, bay, idx - w0, direct, spec)[:, dyn]
        m = seat - bay
        coef = coefs[0] if m >= 1 else coefs[1]
        power = lam ** (m - 1 if m >= 1 else -m)
        c = coef[:, :, s_c] * power[None, :, s_c]
        cross = np.einsum("qjf,qlf->jlf", c.conj(), c) / coef.shape[0]  # (J, J, nfd / s)
        edges[bay] = (edge_spec[bay], cross, np.einsum("qjf,qf->jf", coef, u_st) * power)
    truncation_tail(tail, x, force - tail_static, dt, spacing, edges, freq, lam)
    return outs[0], outs[1], (outs[2] if transmission is not None else None)


def truncation_tail(tail: dict, x: np.ndarray, force: np.ndarray, dt: float, spacing: float,
                    edges: dict, freq: np.ndarray, lam: np.ndarray) -> None:  # fmt: skip
    """Add to ``tail`` the estimated energy spectra of the loads beyond the seats' reach.

    ``edges``: per outermost bay counted on each side, ``None`` (not loaded) or
    ``(spectra, C, S)`` on the block grid ``freq`` [Hz]: the bay's spectra ``F_e(w)``
    [N s] at the seat (pad, sleeper (, base)); ``C_jl = mean_q conj(c_qj) c_ql`` the
    phase-averaged products of its Floquet waves' pad forces per unit force at its phase
    ``q``, ``c_qj = r_qj lambda_j^e`` (J, J, nf - 1; ``lam`` (J, nf - 1) the
    multipliers of the dynamic bins); ``S_j`` [N s] each wave's share of the pad force
    of the static load's burst there (J, nf - 1). The bays ``k = 1..K`` beyond, crossed
    ``T = L / v`` later (ahead; earlier behind), reach the seat through the same
    lattice, ``lambda_j^k`` times each wave:

    - the static load ``P_0`` moves on steadily: its bursts are the edge bay's shifted,
      so their pad forces add coherently, ``sum_j S_j sum_k (lambda_j e^(-+i w T))^k``
      (the steady load's influence line is local: this is, to within its sign, the
      transient of its truncated burst at the reach);
    - the rest ``P_k(w)`` (the DTFT of bay ``k``'s burst of ``force``, the force less
      ``P_0``, [N]) comes at other times: the bays' energies add,
      ``sum_k |P_k|^2 sum_jl conj(lambda_j^k) C_jl lambda_l^k``;

    E_pad(w) = |steady|^2 + the rest (2). 0 Hz not (the static lattice beyond the reach
    is zero); the sum over ``k`` stops where every wave has decayed by 1e-8 in energy.
    The sleeper's and base's are the pad's times their ratio to the pad's in the edge
    bay, band by band (:func:`truncation_levels`). ``tail`` gets ``freq``, ``"pad"``
    ``E_pad`` as a one-sided energy ``2 E / m_fft`` per bin [N^2] (summed over a band:
    that band's energy of the history, Parseval), ``"edge"`` the edge bays' ``|F_e|^2``
    per output in the same units, added over calls (the wheels, one grid), and
    ``"bays"`` the reach in bays.
    """
    m_fft = 2 * (freq.size - 1)
    left, right = min(edges), max(edges)
    tail["bays"] = (right - left + 1) // 2
    if "freq" in tail and not np.array_equal(tail["freq"], freq):
        return  # another block grid (not met: the wheels' bursts are alike)
    bays = np.floor(x / spacing).astype(np.int64)
    if bays.size < 2 or np.any(np.diff(bays) <= -1):
        return  # not a wheel moving on
    period = spacing / (np.mean(np.diff(x)) / dt) if x[-1] > x[0] else np.inf
    omega = 2 * np.pi * freq[1:]
    for edge, sign in ((left, -1), (right, 1)):
        got = edges[edge]
        if got is None:
            continue
        specs, cross, s_st = got
        n_beyond = int(bays[-1]) - edge if sign > 0 else edge - int(bays[0])
        if n_beyond <= 0:
            continue
        # the steady load's bursts, coherent: sum_k z^k = z (1 - z^K) / (1 - z)
        z = lam * np.exp(-1j * sign * omega * period)
        geo = np.where(np.abs(1 - z) > 1e-12, z * (1 - z**n_beyond) / (1 - z + 1e-300), n_beyond)
        e_pad = np.zeros(freq.size)
        e_pad[1:] = np.abs(np.sum(s_st * geo, axis=0)) ** 2
        # the rest, bay by bay on the coarse grid freq[s::s] (the DTFT of a burst of
        # L / (v dt) samples is smooth over 1 / (n_c dt), n_c = m_fft / s >= 2 bursts)
        step_c = TAIL_DECIMATION
        n_c = m_fft // step_c
        lam_c = lam[:, step_c - 1 :: step_c]
        ks = np.arange(1, n_beyond + 1)
        starts = np.searchsorted(bays, edge + sign * ks)
        ends = np.searchsorted(bays, edge + sign * ks + 1)
        longest = int(np.max(ends - starts))
        if n_c < longest:
            continue  # bursts longer than the coarse window (not met)
        e_rest = np.zeros(lam_c.shape[1])
        power = np.ones_like(lam_c)
        for r in range(ks.size):
            if r % TAIL_BATCH == 0:  # the next bays' |P_k|^2, as the sum reaches them
                p2 = _burst_energies(force, starts[r : r + TAIL_BATCH], ends[r : r + TAIL_BATCH],
                                     n_c)  # fmt: skip
            power *= lam_c
            if p2[r % TAIL_BATCH].any():
                e_rest += (
                    p2[r % TAIL_BATCH] * np.einsum("jf,jlf,lf->f", power.conj(), cross, power).real
                )
            if np.max(np.abs(power)) ** 2 < 1e-8:
                break
        e_pad[1:] += np.interp(freq[1:], freq[step_c::step_c], e_rest)
        tail["freq"] = freq
        tail["pad"] = tail.get("pad", 0.0) + 2.0 * e_pad / m_fft
        for i, spec in enumerate(specs):
            tail[i] = tail.get(i, 0.0) + 2.0 * np.abs(spec) ** 2 / m_fft


#: bays beyond the reach whose bursts :func:`truncation_tail` transforms together: the
#: sum over them stops where the waves have decayed (~275 of 521 bays on
#: ballasted_flat_300kmh over 333 m), so the bursts are transformed as it goes
TAIL_BATCH = 64


def _burst_energies(force: np.ndarray, starts: np.ndarray, ends: np.ndarray,
                    n_c: int) -> np.ndarray:  # fmt: skip
    """``|P_k|^2`` of the bursts ``force[starts[k]:ends[k]]``, each zero-padded to ``n_c``
    samples, at the bins 1 .. n_c / 2 (rows of one real FFT each), (K, n_c / 2)."""
    bursts = np.zeros((starts.size, n_c))
    for r, (i0, i1) in enumerate(zip(starts, ends, strict=True)):
        bursts[r, : i1 - i0] = force[i0:i1]
    return np.abs(np.fft.rfft(bursts, axis=1)[:, 1:]) ** 2


def _block_transfers(track: DiscreteTrack, m_fft: int, dt: float, grid_per_bay: int,
                     transmission):  # fmt: skip
    """What :func:`seat_force_blocks` needs of the track on a block's frequency grid
    (``m_fft`` samples of ``dt`` [s]), whatever the load: ``(freq [Hz], Floquet
    amplitudes of the bay's phases (right, left), multipliers, local, sleeper terms,
    base transmission)``; the sleeper terms the ratio on local supports, else the rail
    sums at the seat, pad stiffness and ``m_s w^2``."""
    freq = np.fft.rfftfreq(m_fft, dt)
    omega = 2 * np.pi * freq
    lat = track.lattice(freq[1:])
    # the Floquet amplitudes as (phases, J, nfd) and the multipliers as (J, nfd): each
    # bay's contraction over the phases then runs along contiguous frequencies (three
    # times faster than over the (nfd, J, phases) layout); made in that layout, a chunk
    # of frequencies at a time (bay_amplitudes' values)
    local = is_local(track)
    phases = (track.spacing / grid_per_bay) * np.arange(grid_per_bay)
    # on slabs the rail terms' e^(-mu zeta_q) are the amplitudes' table's (the same
    # products when the lattice's bay is the track's: its phases' values)
    near = None
    if not local and float(lat.spacing) == float(track.spacing):
        near = np.empty((grid_per_bay, lat.n_rail, freq.size - 1), complex)
    coefs = list(lat.bay_amplitudes_by_phase(grid_per_bay, rail_table=near))
    lam = np.ascontiguousarray(lat.lam.T)
    if local:
        extra = sleeper_ratio(track, omega)
    else:
        terms = _rail_terms(lat, phases, near)
        extra = (
            _rail_at_seat(lat, phases, terms),
            track.layers.pad.complex_stiffness(omega) + 0j * omega,
            track.layers.sleeper_mass * omega**2,
            terms,
        )
    base = None if transmission is None else transmission(omega)
    return freq, coefs, lam, local, extra, base


def _static_share(static: np.ndarray, spec0: np.ndarray, k0: int) -> np.ndarray:
    """The 0 Hz pad force [N s] of a bay: the static reactions ``static`` (per load-grid
    position from ``lo``) of its phases (positions ``k0 + q``) times their 0 Hz spectra."""
    ks = k0 + np.arange(spec0.shape[0])
    inside = (ks >= 0) & (ks < static.size)
    return static[ks[inside]] @ spec0[inside]


def _grid_shares(u: np.ndarray, force: np.ndarray, lo: int, hi: int, grid_per_bay: int):
    """Each sample's force [N] shared linearly between the two load-grid positions round
    it (``u`` its position in grid steps from ``lo``): per neighbour, the positions' bay,
    phase within the bay, and share."""
    i0 = np.clip(np.floor(u).astype(int), 0, hi - lo - 1)
    w1 = u - i0
    parts = []
    for row, weight in ((i0, 1.0 - w1), (i0 + 1, w1)):
        k = row + lo
        parts.append((k // grid_per_bay, k % grid_per_bay, force * weight))
    return parts


def _bursts(parts, idx: np.ndarray, n: int) -> tuple[int, np.ndarray, np.ndarray]:
    """The first bay ``b_lo`` that gets a share, and each bay's burst: its first and last
    samples (``n`` and -1 for a bay with none)."""
    b_lo = min(int(part[0].min()) for part in parts)
    b_hi = max(int(part[0].max()) for part in parts)
    first = np.full(b_hi - b_lo + 1, n)
    last = np.full(b_hi - b_lo + 1, -1)
    for bay, _, _ in parts:
        np.minimum.at(first, bay - b_lo, idx)
        np.maximum.at(last, bay - b_lo, idx)
    return b_lo, first, last


def _phase_spectra(parts, bay: int, sample: np.ndarray, m_fft: int, grid_per_bay: int,
                   work: np.ndarray | None = None, out: np.ndarray | None = None):  # fmt: skip
    """The spectra (phases, m_fft // 2 + 1) [N s] of each phase's share of the force in
    ``bay``, over a block of ``m_fft`` samples (``sample`` the samples' index in it).

    ``work``: zeros (grid_per_bay * m_fft,) to write the shares into, left zero again
    (a bay's shares are a few hundred samples of the block: one buffer for every bay
    instead of a new 8 MB array each, whose first touch costs as much again as its
    transform). The shares are summed in sample order either way (``np.add.at``
    as ``np.bincount``). ``out``: complex (grid_per_bay, m_fft // 2 + 1) to write the
    spectra into (likewise one for every bay), else a new array."""
    flat_parts, weights = [], []
    for bays, phase, share in parts:
        sel = bays == bay
        flat_parts.append(phase[sel] * m_fft + sample[sel])
        weights.append(share[sel])
    flat = np.concatenate(flat_parts)
    if work is None:
        work = np.zeros(grid_per_bay * m_fft)
    np.add.at(work, flat, np.concatenate(weights))
    spec = np.fft.rfft(work.reshape(grid_per_bay, m_fft), axis=1, out=out)
    work[flat] = 0.0
    return spec


#: the widest window [samples] of one phase's share of a bay's burst whose spectrum is
#: summed directly (_direct_spectra); wider ones are transformed by FFT (_phase_spectra).
#: At 2^15-sample blocks a (32 x 24) by (24 x 2^15) product takes ~1.3 ms, the 32 FFTs
#: ~4.8 ms: the product's cost grows with the window, the FFTs' does not
DIRECT_MAX_WIDTH = 48


class _Direct(NamedTuple):
    """The direct transforms of a call's bays (:func:`_direct_plan`): phase ``q``'s
    window of ``width`` samples starts at ``start[q]`` of its bay's block; ``table``
    (width, 2 (m/2 + 1)) the real view of ``exp(-2 pi i k tau / m)``, ``twiddle``
    (phases, m/2 + 1) ``exp(-2 pi i k start_q / m)``, ``roots`` (m,) ``exp(-2 pi i j / m)``."""

    start: np.ndarray
    width: int
    table: np.ndarray
    twiddle: np.ndarray
    roots: np.ndarray
    table_r: np.ndarray  # the table's real and imaginary parts, (width, m/2 + 1) each
    table_i: np.ndarray


def _roots_of_unity(m_fft: int, exponents: np.ndarray, roots: np.ndarray) -> np.ndarray:
    """``exp(-2 pi i k e / m)`` for the bins ``k = 0 .. m/2`` (last axis) and each
    exponent ``e`` (leading axes): ``roots[(k e) mod m]``, exact integer reduction (for
    ``m`` a power of 2, as the blocks are, a mask of the low bits: the same indices, also
    for negative ``k e``, without an integer division per value)."""
    k = np.arange(m_fft // 2 + 1)
    return roots[_mod(np.asarray(exponents)[..., None] * k, m_fft)]


def _mod(index: np.ndarray, m: int) -> np.ndarray:
    """``index mod m`` (non-negative), by ``index & (m - 1)`` when ``m`` is a power of 2
    (two's complement: equal to numpy's ``%`` for every integer)."""
    return index & (m - 1) if m & (m - 1) == 0 else index % m


def _direct_plan(parts, idx: np.ndarray, b_lo: int, w0: np.ndarray, m_fft: int,
                 grid_per_bay: int, cache: dict | None) -> _Direct | None:  # fmt: skip
    """The windows of :func:`_direct_spectra` for a call's bays, or ``None`` when a
    phase's share spans more than :data:`DIRECT_MAX_WIDTH` samples (slow wheels: FFT).

    ``w0`` each bay's block start (from ``b_lo``). A phase's share is a burst of about
    ``2 L / (grid_per_bay v dt)`` samples at nearly the same place of every bay's block
    (the burst's own start, ``PRE_SHARE TAIL`` in): its window starts a sample before
    the bays' median start and is two samples longer than the longest burst; a phase
    of a bay whose burst is elsewhere (a bay cut by the run's or the reach's ends) gets
    its own window (:func:`_direct_spectra`). ``cache``: the caller's ``transfers``
    dict, where the tables of one block length and width are kept over calls."""
    n_bays = w0.size
    first = np.full(n_bays * grid_per_bay, np.iinfo(np.int64).max)
    last = np.full(n_bays * grid_per_bay, -1)
    for bays, phase, _ in parts:
        cell = (bays - b_lo) * grid_per_bay + phase
        rel = idx - w0[bays - b_lo]
        np.minimum.at(first, cell, rel)
        np.maximum.at(last, cell, rel)
    used = last >= 0
    width = int(np.max(last[used] - first[used])) + 3
    if width > DIRECT_MAX_WIDTH:
        return None
    first_q = first.reshape(n_bays, grid_per_bay)
    used_q = used.reshape(n_bays, grid_per_bay)
    start = np.array([int(np.median(first_q[used_q[:, q], q])) - 1 if used_q[:, q].any()
                      else 0 for q in range(grid_per_bay)])  # fmt: skip
    key = ("direct", m_fft, width)
    if cache is not None and key in cache:
        roots, table, table_r, table_i = cache[key]
    else:
        roots = np.exp(-2j * np.pi * np.arange(m_fft) / m_fft)
        table = _roots_of_unity(m_fft, np.arange(width), roots)
        table_r, table_i = np.ascontiguousarray(table.real), np.ascontiguousarray(table.imag)
        if cache is not None:
            cache[key] = (roots, table, table_r, table_i)
    return _Direct(start, width, table.view(np.float64), _roots_of_unity(m_fft, start, roots),
                   roots, table_r, table_i)  # fmt: skip


def _bay_windows(parts, bay: int, sample: np.ndarray, plan: _Direct):
    """``bay``'s phase shares in their windows (:class:`_Direct`): ``(shares (phases,
    width), moves (phases,))``, phase ``q``'s share at samples ``s_q + d_q + tau`` of the
    block, ``d_q = moves[q]`` (0 but in a bay cut by the run's or the reach's ends:
    there all windows move alike, and a phase still out of its moved window gets its
    own)."""
    rows, cols, vals = [], [], []
    for bays, phase, share in parts:
        sel = bays == bay
        rows.append(phase[sel])
        cols.append(sample[sel])
        vals.append(share[sel])
    q, t, u = np.concatenate(rows), np.concatenate(cols), np.concatenate(vals)
    n_phases = plan.start.size
    moves = np.zeros(n_phases, dtype=np.int64)
    tau = t - plan.start[q]
    fits = (tau >= 0) & (tau < plan.width)
    if not fits.all():
        firsts = np.full(n_phases, np.iinfo(np.int64).max)
        np.minimum.at(firsts, q, tau)
        moved = int(np.median(firsts[np.unique(q)])) - 1
        if np.count_nonzero((tau >= moved) & (tau < moved + plan.width)) > np.count_nonzero(fits):
            moves[:] = moved
        for p in np.unique(q[(tau < moves[q]) | (tau >= moves[q] + plan.width)]):
            moves[p] = int(t[q == p].min()) - plan.start[p]  # its own window
        tau = tau - moves[q]
    shares = np.zeros((n_phases, plan.width))
    np.add.at(shares, (q, tau), u)
    return shares, moves


def _direct_spectra(parts, bay: int, sample: np.ndarray, plan: _Direct,
                    out: np.ndarray) -> np.ndarray:  # fmt: skip
    """:func:`_phase_spectra` of ``bay`` by direct sums over each phase's window
    (:class:`_Direct`, :func:`_bay_windows`): ``U_q(k) = e^(-2 pi i k s_q / m) sum_tau
    u_q(s_q + tau) e^(-2 pi i k tau / m)``, the sums for all phases as one product of
    the (phases, width) shares with the table, then the windows' shifts. The same sums
    as the FFT's to round-off (the FFT's is ~log2 m ulps, the direct sums' ~width ulps
    of the largest term). ``out`` complex (phases, m/2 + 1), written and returned."""
    shares, moves = _bay_windows(parts, bay, sample, plan)
    np.matmul(shares, plan.table, out=out.view(np.float64))
    moved = np.flatnonzero(moves)
    if moved.size:
        out[moved] *= _roots_of_unity(plan.roots.size, moves[moved], plan.roots)
    out *= plan.twiddle
    return out


#: frequency bins per pass of :func:`_batched_spectra` (every bay's sums over the
#: phases of a few hundred bins at a time, the amplitudes' and spectra's bins in cache)
CHUNK_BINS = 256


def _batched_spectra(windows, exponents: np.ndarray, right: np.ndarray, plan: _Direct,
                     coefs, lam: np.ndarray, rail=None):  # fmt: skip
    """Every loaded bay's pad force spectrum [N s] at the seat, its phases' 0 Hz
    spectra and (``rail`` given) its rail sums at the seat: ``((bays, m/2 + 1), (bays,
    phases), (bays, m/2 + 1) or None)``, the first's 0 Hz bin left 0 (the static
    share's, the caller's), the last's 0 (as the bay loop's).

    ``windows`` each bay's :func:`_bay_windows`; ``exponents`` its multipliers' power
    ``e`` and ``right`` whether it is right of the seat (amplitudes ``coefs[0]``, else
    ``[1]``, (phases, J, nf - 1)). Bin by bin the sums of :func:`seat_force_blocks`' bay
    loop, ``sum_j lambda_j^e sum_q r_qj U_q``, as ``sum_j lambda_j^e sum_q r'_qj V_q``
    (``V_q`` the window sums of :func:`_direct_spectra`, ``r'_qj`` the amplitudes times
    the window's shift ``e^(-2 pi i k s_q / m)``), for all bays a chunk of
    :data:`CHUNK_BINS` bins at a time: the window sums of every bay as one product with
    the table's chunk, each phase's amplitudes read once for all the bays of its side
    (not an 8 MB spectrum and a 16 MB amplitude set streamed per bay).

    ``rail``: the :func:`_rail_terms` of the block grid, for the sums of
    :func:`_rail_at_seat` of each bay in a compiled pass after the pad's
    (:func:`solver.track.seat_sums.rail_sums`, the same window sums), regrouped as
    ``sum_j lambda_j^P g_j + sum_r rho_r^P' h_r`` (``P = |p|``, ``p`` the bay less
    the seat): ``g_j = -sum_r (a1_rj su_r + b1_rj sv_r)``, ``h_r = (1 + c_right) su_r``
    for ``p >= 0`` (``P' = P``), ``g_j = -sum_r (a2_rj sv_r + b2_rj su_r)``, ``h_r =
    (1 + rho c_left) sv_r`` for ``p < 0`` (``P' = P - 1``), with ``su_r = sum_q u_qr U_q``
    and ``sv`` (``J_r`` waves each) summed over the phases first; the powers are the
    pad's (``e``: ``P`` left of the seat, ``P - 1`` right of it, where ``lambda`` is
    folded into ``a2``, ``b2``). The same terms as the bay loop's in another order:
    round-off. (``1 + c_right`` and ``1 + rho c_left`` are round-off themselves, ~1e-14:
    the rail's own waves cancel at the seat; kept, as the bay loop keeps them.)
    """
    from solver.track.seat_sums import pad_sums, rail_sums

    shares = np.stack([w[0] for w in windows])  # (bays, phases, width)
    moves = np.stack([w[1] for w in windows])
    n_bays, n_phases, width = shares.shape
    flat = shares.reshape(n_bays * n_phases, width)
    moved = np.flatnonzero(moves.ravel())
    nf = plan.twiddle.shape[1]
    m_fft = plan.roots.size
    n_right = int(np.count_nonzero(right))
    assert right[:n_right].all()  # the bays in order: those right of the seat first
    table_r, table_i = plan.table_r, plan.table_i
    e_max = int(exponents.max())
    n_chunks = -(-(nf - 1) // CHUNK_BINS)
    pads_r = np.zeros((n_chunks, n_bays, CHUNK_BINS))
    pads_i = np.zeros((n_chunks, n_bays, CHUNK_BINS))
    if rail is not None:
        terms = rail
        n_rail = terms.rho.shape[1]
        # the sides' terms as (side, Jr, J, nf - 1) and (side, Jr, nf - 1), right of the
        # seat (its lambda^P = lambda^e lambda folded in) then left of it
        lam_f = lam.T[:, None, :]
        a_side = np.stack([terms.a2 * lam_f, terms.a1]).transpose(0, 2, 3, 1)
        b_side = np.stack([terms.b2 * lam_f, terms.b1]).transpose(0, 2, 3, 1)
        c_side = np.stack([1.0 + terms.rho * terms.c_left, 1.0 + terms.c_right]).transpose(0, 2, 1)
        rails_r = np.zeros((n_chunks, n_bays, CHUNK_BINS))
        rails_i = np.zeros((n_chunks, n_bays, CHUNK_BINS))
    # the window sums of a chunk, one pair of buffers for every chunk (a chunk's bins
    # beyond the last bin left 0, as in a new buffer)
    vr = np.empty((n_bays * n_phases, CHUNK_BINS))
    vi = np.empty((n_bays * n_phases, CHUNK_BINS))
    for c in range(n_chunks):
        k0 = 1 + c * CHUNK_BINS
        k1 = min(k0 + CHUNK_BINS, nf)
        if k1 - k0 < CHUNK_BINS:
            vr[:, k1 - k0 :] = 0.0
            vi[:, k1 - k0 :] = 0.0
        np.matmul(flat, table_r[:, k0:k1], out=vr[:, : k1 - k0])
        np.matmul(flat, table_i[:, k0:k1], out=vi[:, : k1 - k0])
        if moved.size:
            turn = plan.roots[_mod(moves.ravel()[moved, None] * np.arange(k0, k1), m_fft)]
            v = (vr[moved, : k1 - k0] + 1j * vi[moved, : k1 - k0]) * turn
            vr[moved, : k1 - k0], vi[moved, : k1 - k0] = v.real, v.imag
        powers = np.ones((e_max + 1, lam.shape[0], CHUNK_BINS), complex)
        lam_c = np.ones((lam.shape[0], CHUNK_BINS), complex)
        lam_c[:, : k1 - k0] = lam[:, k0 - 1 : k1 - 1]
        for e in range(1, e_max + 1):  # lambda^e by products, as the bay loop's
            np.multiply(powers[e - 1], lam_c, out=powers[e])
        parts = []  # the shifted amplitudes' real and imaginary parts, each side's
        for coef in coefs:
            shifted = np.zeros((n_phases, coef.shape[1], CHUNK_BINS), complex)
            np.multiply(coef[:, :, k0 - 1 : k1 - 1], plan.twiddle[:, None, k0:k1],
                        out=shifted[:, :, : k1 - k0])  # fmt: skip
            parts += [np.ascontiguousarray(shifted.real), np.ascontiguousarray(shifted.imag)]
        shape = (n_bays, n_phases, CHUNK_BINS)
        power_r, power_i = np.ascontiguousarray(powers.real), np.ascontiguousarray(powers.imag)
        pad_sums(vr.reshape(shape), vi.reshape(shape), *parts, power_r, power_i,
                 exponents, n_right, pads_r[c], pads_i[c])  # fmt: skip
        if rail is not None:
            f = slice(k0 - 1, k1 - 1)
            rail_parts = []  # real and imaginary parts, a chunk of CHUNK_BINS bins each
            for x in (terms.u[:, :, f] * plan.twiddle[:, None, k0:k1],
                      terms.v[:, :, f] * plan.twiddle[:, None, k0:k1],
                      a_side[..., f], b_side[..., f], c_side[..., f]):  # fmt: skip
                part = np.zeros(x.shape[:-1] + (CHUNK_BINS,), complex)
                part[..., : k1 - k0] = x
                rail_parts += [np.ascontiguousarray(part.real), np.ascontiguousarray(part.imag)]
            rho_powers = np.ones((e_max + 1, n_rail, CHUNK_BINS), complex)
            rho_c = np.ones((n_rail, CHUNK_BINS), complex)
            rho_c[:, : k1 - k0] = terms.rho[f].T
            for e in range(1, e_max + 1):
                np.multiply(rho_powers[e - 1], rho_c, out=rho_powers[e])
            rail_sums(vr.reshape(shape), vi.reshape(shape), *rail_parts, power_r, power_i,
                      np.ascontiguousarray(rho_powers.real),
                      np.ascontiguousarray(rho_powers.imag), exponents, n_right, rails_r[c],
                      rails_i[c])  # fmt: skip
    pads = _bins_of_chunks(pads_r, pads_i, nf)
    rails = None if rail is None else _bins_of_chunks(rails_r, rails_i, nf)
    return pads, shares.sum(axis=2), rails


def _bins_of_chunks(real: np.ndarray, imag: np.ndarray, nf: int) -> np.ndarray:
    """The (bays, nf) complex spectra of :func:`_batched_spectra`'s chunked real and
    imaginary parts (chunks, bays, CHUNK_BINS) of the bins 1 .. nf - 1, the 0 Hz bin 0:
    the parts written into the real and imaginary views of the result (the bins a
    whole number of chunks, as on every block: ``nf - 1`` a power of 2), not a complex
    sum and its transposed copy."""
    n_chunks, n_bays, chunk = real.shape
    out = np.zeros((n_bays, nf), complex)
    if n_chunks * chunk == nf - 1:
        body = out[:, 1:].reshape(n_bays, n_chunks, chunk)  # a view: splits the bins' axis
        body.real[...] = real.transpose(1, 0, 2)
        body.imag[...] = imag.transpose(1, 0, 2)
    else:
        out[:, 1:] = (real + 1j * imag).transpose(1, 0, 2).reshape(n_bays, -1)[:, : nf - 1]
    return out


def _rail_at_seat(lat, phases: np.ndarray, terms: _RailTerms | None = None):
    """The rail displacement at a seat, summed over one bay's load positions.

    By reciprocity (the receptance is symmetric) the rail at seat ``n`` under a unit
    load at ``x`` is the rail at ``x`` under a unit load at the seat: the lattice's
    response to a load at ``zeta = 0`` (:meth:`~solver.track.periodic.Lattice.
    rail_responses`, the closed-form sums of :func:`~solver.track.periodic._lattice_sums`)
    at ``x = p L + xi``, ``p`` the bay from the seat and ``xi`` one of ``phases`` (q,).
    With ``u = e^(-mu xi)``, ``v = e^(-mu (L - xi))`` and ``P = |p|``:

        p >= 0:  w = sum_j A_j [u (rho^P - a1 . lambda^P + rho^P c_r) - v b1 . lambda^P],
        p < 0:   w = sum_j A_j [v (rho^(P-1) - a2 . lambda^P + rho^P c_l) - u b2 . lambda^P].

    Returns ``sums(p, spec)``: ``sum_q w(p L + xi_q) spec[q]`` (nf,) for ``spec`` (q, nf)
    on the lattice's frequencies, so a bay costs two (nf, J_r, q) contractions instead
    of the response at every position. ``terms``: :func:`_rail_terms` of ``lat`` and
    ``phases``, if made already.
    """
    t = _rail_terms(lat, phases) if terms is None else terms
    u, v, a1, b1, a2, b2, c_right, c_left, rho, log_lam = t
    # lambda^P and rho^P of a bay distance P made for the bay P to one side of the seat
    # and kept for the bay P to the other side (a run's bays span both sides: ~2 ms of
    # the ~10 ms of a bay's sums at 16384 frequencies), then dropped
    other_side: dict[int, tuple[np.ndarray, np.ndarray]] = {}

    def sums(p: int, spec: np.ndarray) -> np.ndarray:
        big_p = abs(p)
        if big_p in other_side:
            lam_p, rho_p = other_side.pop(big_p)
        else:
            lam_p = np.exp(big_p * log_lam)[:, None, :]  # (nf, 1, J)
            rho_p = rho**big_p
            if big_p:
                other_side[big_p] = (lam_p, rho_p)
        su = np.einsum("qjf,qf->jf", u, spec).T  # (nf, Jr)
        sv = np.einsum("qjf,qf->jf", v, spec).T
        if p >= 0:
            near = rho_p - (a1 * lam_p).sum(-1) + rho_p * c_right
            return np.sum(su * near - sv * (b1 * lam_p).sum(-1), axis=1)
        near = rho_p / rho - (a2 * lam_p).sum(-1) + rho_p * c_left
        return np.sum(sv * near - su * (b2 * lam_p).sum(-1), axis=1)

    return sums


class _RailTerms(NamedTuple):
    """The terms of :func:`_rail_at_seat`'s sums: ``A u`` and ``A v`` (q, Jr, nf),
    ``a1, b1, a2, b2`` (nf, Jr, J), ``c_right, c_left`` and ``rho`` (nf, Jr), and
    ``log lambda`` (nf, J)."""

    u: np.ndarray
    v: np.ndarray
    a1: np.ndarray
    b1: np.ndarray
    a2: np.ndarray
    b2: np.ndarray
    c_right: np.ndarray
    c_left: np.ndarray
    rho: np.ndarray
    log_lam: np.ndarray


def _rail_terms(lat, phases: np.ndarray, near: np.ndarray | None = None) -> _RailTerms:
    """:func:`_rail_at_seat`'s terms of the lattice ``lat`` and the bay's ``phases``;
    ``near``: ``e^(-mu phases)`` as (q, Jr, nf) if made already
    (:meth:`~solver.track.periodic.Lattice.bay_amplitudes_by_phase`'s ``rail_table``)."""
    nr = lat.n_rail
    r_plus, r_minus = lat.amplitudes(np.zeros(1))
    rp, rm = r_plus[:, None, :, 0], r_minus[:, None, :, 0]  # (nf, 1, J)
    rho_r = lat.rho[:, :nr, None]  # (nf, Jr, 1)
    lam = lat.lam[:, None, :]
    to_lam, to_one = 1.0 / lat.gaps(nr), 1.0 / (1.0 - rho_r * lam)  # 1 / (lambda - rho_r)
    a1, b1, a2, b2 = rp * to_lam, rp * to_one, rm * to_lam, rm * to_one  # (nf, Jr, J)
    c_right = a1.sum(-1) - b2.sum(-1)
    c_left = a2.sum(-1) - b1.sum(-1)
    amp, mu = lat.rail.amplitude, lat.rail.decay  # (nf, Jr)
    rho = np.exp(-mu * lat.spacing)
    # A u and A v as (q, Jr, nf): the contraction over the phases along contiguous
    # frequencies
    if near is None:
        u = np.ascontiguousarray(
            (amp[:, :, None] * np.exp(-mu[:, :, None] * phases[None, None, :])).transpose(2, 1, 0)
        )
    else:  # the same products, in the (q, Jr, nf) layout
        u = amp.T[None, :, :] * near
    v = np.ascontiguousarray(
        (amp[:, :, None] * np.exp(-mu[:, :, None] * (lat.spacing - phases[None, None, :])))
        .transpose(2, 1, 0)
    )  # fmt: skip
    log_lam = np.log(lat.lam)
    return _RailTerms(u, v, a1, b1, a2, b2, c_right, c_left, rho, log_lam)


#: most samples of static load put before a run (a 2^20 window with the run)
MAX_PRE_SAMPLES = 2**19
#: track models whose rail seats the time domain runs on (DiscreteTrack)
SEAT_MODELS = ("rigid_base", "ballasted", "slab_beam")
#: the seat forces' track model does not see track.foundation "ground"
GROUND_WARNING = (
    "track.pad_force.time, track.sleeper_force.time: the seat forces are computed from "
    "the contact force on the track on a rigid base; the coupling to the ground "
    "(track.foundation 'ground') is not in them"
)


def static_line(track: DiscreteTrack, x: np.ndarray, seat: int, grid_per_bay: int) -> np.ndarray:
    """Static pad force [N/N] at ``seat`` of a unit load at ``x`` [m], (N,).

    The exact static lattice (:meth:`DiscreteTrack.static_receptance`'s reactions) at
    ``grid_per_bay`` positions per bay, interpolated linearly (the histories' grid).
    """
    x = np.asarray(x, dtype=float)
    step = track.spacing / grid_per_bay
    reach = min(MAX_BAYS, track.static_seats()) * track.spacing
    xc = seat * track.spacing
    lo = np.floor(max(x.min(), xc - reach) / step)
    hi = np.ceil(min(x.max(), xc + reach) / step)
    if hi < lo:
        return np.zeros(x.size)
    grid = step * np.arange(lo, max(hi, lo + 1) + 1)
    line = seat_reactions(track, np.zeros(1), grid, seat)[0].real
    return np.interp(x, grid, line, left=0.0, right=0.0)


def _seat_of(scenario, summary: dict, run_length: float, x0: float) -> tuple[int, str]:
    """The rail seat reported and why: given, at the first wheel-flat impact, mid-run."""
    spacing = float(scenario.track.sleeper_spacing)
    given = scenario.analysis.time_domain.seat_force_position
    if given is not None:
        return int(np.round(given / spacing)), "analysis.time_domain.seat_force_position"
    if "wheel_flat_first_impact_m" in summary:
        x = float(summary["wheel_flat_first_impact_m"])
        return int(np.round(x / spacing)), "the rail seat nearest the first wheel-flat impact"
    return int(np.round((x0 + 0.5 * run_length) / spacing)), "the rail seat nearest mid-run"


def _every_wheel(model, forces, starts, static_loads, dt, speed, seat, n_pre, transmission,
                 tail=None):  # fmt: skip
    """The seat's pad, sleeper and base force [N] (base ``None`` without
    ``transmission``) and its static pad force, superposed over the wheels (their
    contact forces [N] from ``starts`` [m], each preceded by ``n_pre`` samples of its
    static load: the run starts from static equilibrium)."""
    n = forces[0].size
    pad, sleeper = np.zeros(n), np.zeros(n)
    base = np.zeros(n) if transmission is not None else None
    static = np.zeros(n)
    transfers: dict = {}  # the wheels' blocks share their grid's lattice terms
    for i, force in enumerate(forces):
        x0 = float(starts[i])
        padded = np.concatenate([np.full(n_pre, static_loads[i]), force])
        x_pre = x0 - speed * dt * n_pre
        p_i, s_i, b_i = seat_force_blocks(
            model, padded, dt, speed, x_pre, seat, transmission=transmission,
            transfers=transfers, tail=tail, tail_static=float(static_loads[i]),
        )  # fmt: skip
        pad += p_i[n_pre:]
        sleeper += s_i[n_pre:]
        if base is not None:
            base += b_i[n_pre:]
        x = x0 + speed * dt * np.arange(n)
        static += static_loads[i] * static_line(model, x, seat, GRID_PER_BAY)
    return pad, sleeper, base, static


def time_domain_seat_forces(scenario, vehicle, td, model=None) -> None:
    """Pad, sleeper and base force histories at one rail seat, added to a time-domain run.

    ``td`` a :class:`~solver.time_domain.TimeDomainResult` with its contact forces
    (``contact_force.time[.wheelN]``, N); ``vehicle`` the vehicle model (its
    ``wheel_offsets`` [m]). The wheels ran at ``x_i(t) = -offset_i + v t`` from a sleeper
    (:mod:`solver.time_domain.simulate`); every wheel's force loads the seat of the
    scenario's own track, the frequency domain's model (superposition of (1), the
    module docstring). Series: ``track.pad_force.time``,
    ``track.sleeper_force.time`` (the sleeper's, or the embedded block's, force on the
    layer below; the pad force when there is no sleeper) and, for ballasted tracks on
    spring/mass layers, ``track.base_force.time`` (the force on the rigid base under
    the seat, :func:`solver.track.layers.stack_transmission`). Summary: the seat's
    position, the peaks and the pad force's dynamic amplification factor (peak over the
    static loads' peak at that seat). Tracks without rail seats get a note instead.
    ``model``: the chain's track model; used when it is the scenario's
    :class:`DiscreteTrack` (on a rigid foundation), whose static lattice the time
    domain has already solved, else the track is built here.
    """
    track = scenario.track
    if (
        track.model not in SEAT_MODELS
        or track.support != "discrete"
        or track.foundation not in ("rigid", "ground")
    ):
        td.summary["track_seat_forces"] = (
            "not computed: pad and sleeper forces need a rail-seat track (rigid_base, "
            "ballasted or slab_beam on discrete supports) that the time domain runs on"
        )
        return
    from solver.track import build_track
    from solver.track.layers import stack_transmission

    if not isinstance(model, DiscreteTrack):  # e.g. the coupled track on the ground
        model = build_track(track)  # the scenario's own track: its damping model, (1)
    assert isinstance(model, DiscreteTrack)
    dt = 1.0 / float(scenario.analysis.time_domain.sample_rate)
    speed = float(scenario.speed)
    offsets = np.asarray(vehicle.wheel_offsets, dtype=float)
    forces = []
    for i in range(offsets.size):
        name = "contact_force.time" + ("" if i == 0 else f".wheel{i + 1}")
        forces.append(next(s for s in td.series if s.name == name).values)
    n = forces[0].size
    run_length = speed * dt * (n - 1)
    seat, why = _seat_of(scenario, td.summary, run_length, -float(offsets[0]))
    static_loads = np.asarray(vehicle.matrices().static_loads, dtype=float)
    # the run starts from static equilibrium: the static loads have always been moving
    # along (solver.time_domain.simulate), so each history is preceded by its static
    # load over the seats' reach (or, at rest, by TAIL seconds)
    reach = min(MAX_BAYS, model.static_seats()) * model.spacing
    n_pre = int(np.ceil(reach / (speed * dt))) if speed > 0.0 else int(np.ceil(TAIL / dt))
    n_pre = min(n_pre, MAX_PRE_SAMPLES)
    lay = model.layers
    ballasted = track.model == "ballasted" and model.continuum is None
    # springs alone pass the sleeper's force on unchanged (stack_transmission = 1)
    massive = ballasted and any(not isinstance(layer, Spring) for layer in lay.substructure)
    transmission = (lambda w: stack_transmission(lay.substructure, w)) if massive else None
    tail: dict = {}
    pad, sleeper, base, static = _every_wheel(
        model, forces, -offsets, static_loads, dt, speed, seat, n_pre, transmission, tail
    )
    if ballasted and not massive:
        base = sleeper.copy()
    axis = (time_axis(dt * np.arange(n)),)
    td.series += [
        Series("track.pad_force.time", "time_history", "force", "N", axis, pad,
               sample_rate=1.0 / dt),
        Series("track.sleeper_force.time", "time_history", "force", "N", axis, sleeper,
               sample_rate=1.0 / dt),
    ]  # fmt: skip
    summary = {
        "track_seat_force_position_m": seat * model.spacing,
        "track_seat_force_seat": why,
        "pad_force_max_N": float(pad.max()),
        "sleeper_force_max_N": float(sleeper.max()),
    }
    if base is not None:
        td.series.append(
            Series("track.base_force.time", "time_history", "force", "N", axis, base,
                   sample_rate=1.0 / dt)
        )  # fmt: skip
        summary["base_force_max_N"] = float(base.max())
    outputs = [("track.pad_force.time", pad), ("track.sleeper_force.time", sleeper)]
    if base is not None:
        outputs.append(("track.base_force.time", base))
    summary.update(truncation_summary(tail, outputs, dt, td.warnings))
    if track.foundation == "ground":
        td.warnings.append(GROUND_WARNING)
    if static.max() > 0.0:
        summary["pad_force_static_max_N"] = float(static.max())
        summary["pad_force_dynamic_amplification_factor"] = float(pad.max() / static.max())
    td.summary.update(summary)


#: the coarsening of the block grid on which the estimate of the force beyond the
#: reach (less the steady load) is summed bay by bay (truncation_tail)
TAIL_DECIMATION = 8

#: the estimated band-level change from the bays not counted above which a warning is
#: given [dB] (the refinement threshold of the tunnel and slab convergence checks)
TRUNCATION_WARNING_DB = 0.5


def _level_change(ratio: float) -> float:
    """The level change [dB] a neglected part of energy ``ratio`` times the part kept
    can make, either way: ``10 log10(1 + r)`` if it adds in energy, ``-10 log10(1 - r)``
    if it cancels as much of the kept part (the steady load's truncation transient, in
    the kept part, is what the bays beyond cancel), the larger, at most 20 dB."""
    return float(max(10.0 * np.log10(1.0 + ratio), -10.0 * np.log10(max(1.0 - ratio, 0.01))))


def truncation_levels(tail: dict, outputs, dt: float) -> dict[str, dict]:
    """Per output ``(name, history [N])``: the estimated change [dB] of its third-octave
    band levels if the loads beyond the reach were counted, :func:`_level_change` of
    ``E_tail / E`` with ``E_tail`` of :func:`truncation_tail` and ``E`` the history's
    own energy (less its mean) in each band (``centre_Hz`` exact centres, the bands of
    :func:`solver.metrics.filterbank.default_bands`): ``bands_dB``, their largest
    ``max_dB`` at ``at_Hz``, and ``rms_dB`` that of the whole dynamic history."""
    from solver import bands
    from solver.metrics import filterbank

    out: dict[str, dict] = {}
    if "freq" not in tail:
        return out
    freq = tail["freq"]
    for i, (name, history) in enumerate(outputs):
        n = history.size
        index = filterbank.default_bands(1.0 / dt, n * dt)
        if i not in tail or len(index) == 0:
            continue
        edge_pad, edge_i = tail[0], tail[i]
        f_h = np.fft.rfftfreq(n, dt)
        e_h = 2.0 * np.abs(np.fft.rfft(history - history.mean())) ** 2 / n
        centre = np.asarray(bands.exact_centre(index), dtype=float)
        levels = []
        for c in centre:
            lo, hi = c * 2 ** (-1 / 6), c * 2 ** (1 / 6)
            kept = e_h[(f_h >= lo) & (f_h < hi)].sum()
            band = (freq >= lo) & (freq < hi)
            share = edge_i[band].sum() / edge_pad[band].sum() if edge_pad[band].any() else 1.0
            lost = tail["pad"][band].sum() * share
            levels.append(_level_change(lost / kept) if kept > 0.0 else 0.0)
        k = int(np.argmax(levels))
        share = edge_i[1:].sum() / edge_pad[1:].sum() if edge_pad[1:].any() else 1.0
        rms = _level_change(tail["pad"][1:].sum() * share / max(e_h[1:].sum(), 1e-300))
        out[name] = {"bands_dB": levels, "centre_Hz": centre.tolist(), "max_dB": levels[k],
                     "at_Hz": float(centre[k]), "rms_dB": float(rms)}  # fmt: skip
    return out


def truncation_summary(tail: dict, outputs, dt: float, warnings: list) -> dict:
    """Summary values of the seats' truncation (:func:`truncation_levels`): the bays
    counted either side of the seat, the largest estimated band-level change of the
    seat's histories and that of their rms [dB]; above :data:`TRUNCATION_WARNING_DB`
    a warning appended to ``warnings``."""
    bays = int(tail.get("bays", 0))
    levels = truncation_levels(tail, outputs, dt)
    summary: dict = {
        "track_seat_forces.bays_counted": bays,
        "track_seat_forces.truncation_dB": max((v["max_dB"] for v in levels.values()),
                                               default=0.0),
        "track_seat_forces.truncation_rms_dB": max((v["rms_dB"] for v in levels.values()),
                                                   default=0.0),
    }  # fmt: skip
    if summary["track_seat_forces.truncation_dB"] > TRUNCATION_WARNING_DB:
        name = max(levels, key=lambda k: levels[k]["max_dB"])
        v = levels[name]
        warnings.append(
            f"{name}: the seat forces count the loads of {bays} bays either side of the "
            f"seat; those beyond would change its third-octave levels by about "
            f"{v['max_dB']:.2f} dB (estimated, at {v['at_Hz']:.0f} Hz; its rms by "
            f"{v['rms_dB']:.3f} dB) (summary track_seat_forces.truncation_dB)"
        )
    return summary
