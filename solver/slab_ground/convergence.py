"""Convergence the slab/ground result vouches for: one refinement step, at the scenario's
own outputs, and self-refinement up to a bounded cost.

The slab/ground model truncates the plate modes (``K_m``) and the radial quadrature of
the ground mobilities (``k_max``, panel width); both are set by :class:`Discretisation`.
One refinement step (:func:`refined`) raises the mode wavenumber limit by ``MODE_STEP``
(so the radial quadrature's ``k_max = quadrature_factor K_m`` grows with it) and narrows
the radial panels by ``PANEL_STEP`` (1: kept, for cost; the panels' own refinement
changes ``G_s`` by < 0.3 % and Gamma matches a plain Cartesian quadrature to ~1e-6,
tests/test_slab_ground.py). The check evaluates, exactly at the lines of up to
``CHECK_FREQUENCIES`` third-octave bands of the scenario's grid (log-spaced, the top one
included, ``BAND_LINES`` lines each; :func:`check_bands`), every output the scenario
reports from the slab: ``slab.point_receptance``, ``slab.receptance``,
``track.receptance`` and each receiver's displacement per unit rail force. The metric
(``summary.slab.convergence_metric``) is what users read: the slab's own outputs are
smooth and are compared narrow band, ``max |20 log10(|y_refined| / |y|)|`` over the
lines; a receiver is compared by its third-octave band level of a unit rail force,
``|10 log10(mean |T_refined|^2 / mean |T|^2)|`` over each band's lines (the rail force
spectrum hardly depends on the slab's truncation, so this is the change of
``receiver.<name>.third_octave``): narrow-band dips that move in frequency with the mode
count change a single line by several dB and no band level. Off the slab the receivers
are truly truncation-limited where the ground's Rayleigh wavenumber exceeds about
``K_m / 1.3``: the far field is the Rayleigh wave the slab's traction radiates, and the
traction's modes do not resolve it (tram soft ground: the 125 and 160 Hz band levels 8
and 16 m off change by 2.2-2.5 dB from 405 to 886 modes, then by 0.2 and 0.7 dB to 1567,
while the 200 Hz band changes by 0.3 then 3 dB; below 100 Hz < 0.4 dB;
benchmarks/slab_receiver_convergence.py); the warning then says so and names the bands
up to which the result is within the threshold. The largest change is
``summary.slab.convergence_dB``; both levels are solved exactly at those frequencies.
The plain plate modal sum converges as ``K_m^-2`` at a
point load (the tail ``sum_{k > K} 1 / (norm D k^4)`` over a mode density ``~ k``;
measured on the stiff-ground tram slab: 0.57 / 0.29 / 0.14 dB at 2.5 / 3.5 / 5 k_b), so
the error of a level with wavenumber ratio ``r`` to the next is estimated by Richardson's
rule (conservative once the omitted modes' residual flexibility, on by default,
``solver.slab_ground.residual``, removes that leading term),
``e = Delta r^2 / (r^2 - 1)`` for the coarser level and ``Delta / (r^2 - 1)`` for the
finer (``summary.slab.convergence_error_estimate_dB``). When ``e`` exceeds
``THRESHOLD_DB`` the model adopts the refined level (already built for the check) and
checks again, at most ``MAX_REFINEMENTS`` times and never beyond ``MAX_MODES`` modes;
then it warns. References: Richardson & Gaunt (1927), Phil. Trans. R. Soc. A 226;
Roache (1998), Verification and Validation in Computational Science, ch. 5.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from solver import bands
from solver.slab_ground.slab import Discretisation, SlabGround

#: most check frequencies / third-octave check bands (taken from the scenario's grid)
CHECK_FREQUENCIES = 8
#: most grid lines per check band (the band level of a receiver is their mean power)
BAND_LINES = 5
#: the change (its Richardson estimate) above which the model refines itself [dB]
THRESHOLD_DB = 0.5
#: one refinement step: mode wavenumber limit x MODE_STEP, radial panels / PANEL_STEP
MODE_STEP = 1.5
PANEL_STEP = 1.0
#: convergence order of the modal sum at a point load (module docstring)
ORDER = 2.0
#: the bounded cost: at most this many refinements, and no level beyond MAX_MODES modes
MAX_REFINEMENTS = 2
MAX_MODES = 1500


def refined(d: Discretisation) -> Discretisation:
    """One refinement step of ``d`` (module docstring)."""
    return dataclasses.replace(
        d,
        mode_factor=d.mode_factor * MODE_STEP,
        rayleigh_factor=d.rayleigh_factor * MODE_STEP,
        min_modes_across=int(np.ceil(d.min_modes_across * MODE_STEP)),
        panel_factor=d.panel_factor * PANEL_STEP,
    )


def check_bands(grid: np.ndarray) -> tuple[np.ndarray, np.ndarray | None, list[np.ndarray]]:
    """The check's frequencies: up to ``CHECK_FREQUENCIES`` third-octave bands wholly
    inside ``grid`` [Hz] (log-spaced, the top one included), each sampled at up to
    ``BAND_LINES`` of the grid's lines spread over the band. Returns the frequencies
    (sorted), the bands' indices and, per band, the positions of its lines among the
    frequencies; no bands (a grid too coarse or short): :func:`check_frequencies`, one
    line per "band", and ``None`` for the indices."""
    grid = np.unique(np.asarray(grid, dtype=float))
    idx = bands.bands_in_grid(grid) if grid.size > 1 else np.zeros(0, dtype=int)
    # a grid coarser than a band's width has no line in it: such bands are not checked
    idx = np.array([b for b in idx if np.any(_in_band(grid, b))], dtype=int)
    if idx.size == 0:
        f = check_frequencies(grid)
        return f, None, [np.array([i]) for i in range(f.size)]
    if idx.size > CHECK_FREQUENCIES:
        pick = np.unique(np.round(np.linspace(0, idx.size - 1, CHECK_FREQUENCIES)).astype(int))
        idx = idx[pick]
    lines = []
    for b in idx:
        inside = grid[_in_band(grid, b)]
        take = np.unique(np.round(np.linspace(0, inside.size - 1, BAND_LINES)).astype(int))
        lines.append(inside[take])
    f = np.unique(np.concatenate(lines))
    return f, idx, [np.searchsorted(f, x) for x in lines]


def _in_band(grid: np.ndarray, band: int) -> np.ndarray:
    """Which of ``grid``'s lines [Hz] lie in third-octave band ``band``."""
    lo, hi = bands.band_edges(bands.exact_centre(band))
    return (grid >= lo) & (grid < hi)


def band_change_dB(a: np.ndarray, b: np.ndarray, members: list[np.ndarray]) -> np.ndarray:
    """Per check band, ``|10 log10(mean |b|^2 / mean |a|^2)|`` over its lines [dB]: the
    change of the band level of the response to a unit (white) rail force."""
    out = np.empty(len(members))
    for i, m in enumerate(members):
        pa = np.mean(np.abs(a[m]) ** 2)
        pb = np.mean(np.abs(b[m]) ** 2)
        out[i] = abs(10.0 * np.log10(max(pb, 1e-300) / max(pa, 1e-300)))
    return out


def check_frequencies(grid: np.ndarray) -> np.ndarray:
    """Up to ``CHECK_FREQUENCIES`` nodes of ``grid`` [Hz], log-spaced, the top included."""
    grid = np.unique(np.asarray(grid, dtype=float))
    positive = grid[grid > 0.0]
    if positive.size <= CHECK_FREQUENCIES:
        return positive if positive.size else grid[-1:]
    targets = np.geomspace(positive[0], positive[-1], CHECK_FREQUENCIES)
    idx = np.unique(np.abs(positive[None, :] - targets[:, None]).argmin(axis=1))
    return positive[idx]


def outputs(
    model, frequency: np.ndarray, x0: float, points: np.ndarray, exact: bool
) -> dict[str, np.ndarray]:
    """The slab model's reported quantities at ``frequency`` [Hz]: name -> complex (nf,)
    [m/N]; receivers ``points`` (npts, 2 or 3: x, y and depth z) [m] per unit rail force
    at ``x0`` [m].

    ``exact`` solves at ``frequency`` only (the refined level); otherwise the model's own
    internal grid is used (exact at its nodes, which the check frequencies are when the
    scenario's grid is the internal grid), the work the result's series reuse. The exact
    outputs come from one modal solve at ``frequency`` (``SlabOnGround.solve_exact``),
    which the internal grid of the model adopted then reuses.
    """
    if exact and hasattr(model, "solve_exact"):
        model.solve_exact(frequency)
    out = {
        "slab.point_receptance": model.rail_line_point_receptance(frequency, x0, exact=exact),
        "slab.receptance": model.slab_receptance(frequency, [x0], [x0], exact=exact)[:, 0, 0],
    }
    if model.rail is not None:
        rail = model.rail.receptance(frequency, np.array([0.0]))[:, 0]
        out["track.receptance"] = out["slab.receptance"] + rail
    if points.size:
        disp = model.surface_response(frequency, points, x0, exact=exact)
        for j in range(points.shape[0]):
            out[f"receiver[{j}]"] = disp[:, j]
    return out


def change_spectrum_dB(a: dict[str, np.ndarray], b: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Per output, ``|20 log10(|b| / |a|)|`` at each frequency [dB]."""
    out = {}
    for name, va in a.items():
        ratio = np.abs(b[name]) / np.maximum(np.abs(va), np.finfo(float).tiny)
        out[name] = np.abs(20.0 * np.log10(np.maximum(ratio, 1e-300)))
    return out


def change_dB(a: dict[str, np.ndarray], b: dict[str, np.ndarray]) -> dict[str, float]:
    """Per output, ``max |20 log10(|b| / |a|)|`` over the frequencies [dB]."""
    return {name: float(np.max(v)) for name, v in change_spectrum_dB(a, b).items()}


def _by_band(
    values: dict[str, np.ndarray], refined_values: dict[str, np.ndarray], members
) -> dict[str, np.ndarray]:
    """Per output, the change in each check band [dB]: slab outputs (smooth) narrow band,
    the largest ``|20 log10 ratio|`` over the band's lines; receivers the change of their
    band level (:func:`band_change_dB`)."""
    narrow = change_spectrum_dB(values, refined_values)
    out = {}
    for name, spectrum in narrow.items():
        if name.startswith("receiver["):
            out[name] = band_change_dB(values[name], refined_values[name], members)
        else:
            out[name] = np.array([spectrum[m].max() for m in members])
    return out


def converge(make_model, d: Discretisation, frequency_grid, x0: float, points, names):
    """The model at a level whose estimated error is within ``THRESHOLD_DB``, or the
    finest level the bounded cost allows; and what was found (a dict for the summary,
    and warnings).

    ``make_model(discretisation, base)`` builds the track model (``base`` a slab part to
    reuse or ``None``); ``names`` the receivers' names in ``points`` order. The metric
    (``summary.slab.convergence_metric``): the slab's own outputs narrow band at the
    check bands' lines; each receiver by its third-octave band level of a unit rail
    force in each check band (what ``receiver.<name>.third_octave`` reads: narrow-band
    dips that move in frequency with the mode count change no band level).

    Of each pair the refined level is solved first: the coarse level is nested in it
    (its modes and radial panels the refined level's first ones), so it takes its
    angular overlaps, receiver transforms and the check frequencies' radial weights from
    the refined level's (the same values: ``SlabGround.lend_overlaps``,
    ``lend_receivers``, ``lend_weights``) instead of computing them again. Every output
    of the check comes from the rail load at ``x0``: at the slab centre (``x0 = 0``) that
    load is symmetric and excites no x-odd mode, so a refined level whose mobilities are
    summed panel by panel solves only the x-even classes (``SlabGround.solve_only``, the
    same outputs to round-off; measured bitwise on the stiff tram), and solves every
    class again once adopted (``SlabGround.solve_all``).
    """
    f, band_idx, members = check_bands(frequency_grid)
    points = np.asarray(points, dtype=float)
    points = np.atleast_2d(points) if points.size else np.zeros((0, 2))
    model = make_model(d, None)
    values = None  # the adopted level's outputs, after its check level's (below)
    r2 = MODE_STEP**ORDER
    refinements = 0
    record: dict[str, Any] = {}
    warnings: list[str] = []
    while True:
        d_next = refined(d)
        probe = SlabGround(model.slab, model.kernel.ground, model.design_frequency, d_next)
        if probe.modes.count > MAX_MODES:
            if not record:
                warnings.append(
                    f"slab/ground convergence not checked: the refinement step needs "
                    f"{probe.modes.count} modes (bound {MAX_MODES})"
                )
            break
        check = make_model(d_next, probe)
        # the finer level first: its pass over the radial panels also gives the nested
        # coarse level's overlaps, and its receivers' transforms and its radial weights
        # the coarse ones (the same sums: SlabGround.lend_overlaps, lend_receivers,
        # lend_weights)
        probe.lend_overlaps(model.base)
        # the outputs all come from the rail load at x0: a symmetric one (x0 = 0) needs
        # only the classes it excites (SlabGround.solve_only; the coarse level computes
        # the other classes' overlaps itself)
        restricted = probe.solve_only(x0, f.size)
        values_next = outputs(check, f, x0, points, exact=True)
        probe.lend_overlaps(None)
        probe.lend_receivers(model.base)
        probe.lend_weights(model.base)
        if values is None:
            values = outputs(model, f, x0, points, exact=True)
        record = _record(model, check, _by_band(values, values_next, members), r2)
        if record["estimate"] <= THRESHOLD_DB or refinements >= MAX_REFINEMENTS:
            break
        # adopt the finer level (built for the check): the same pair estimates its error
        model, values, d = check, values_next, d_next
        if restricted:  # its series need every class, its exact solves are partial
            model.base.solve_all()
            model.forget_exact()
        refinements += 1
        _adopted(record, model, r2)
        if record["estimate"] <= THRESHOLD_DB:
            break
    if values is None:  # not checked: the adopted level's exact outputs as when checked
        outputs(model, f, x0, points, exact=True)
    summary, found = _summary(record, refinements, f, band_idx, members, names, model, points)
    model.convergence = summary
    model.warnings = list(getattr(model, "warnings", [])) + warnings + found
    return model


def _record(model, check, by_band: dict[str, np.ndarray], r2: float) -> dict[str, Any]:
    """What one refinement step found: the change of each output [dB] (its worst band),
    the worst output, and the Richardson factor that turns the change into the coarse
    level's error estimate (``r2 / (r2 - 1)``, ``r2`` the step's error ratio)."""
    per_output = {k: float(v.max()) for k, v in by_band.items()}
    worst = max(per_output, key=lambda k: per_output[k])
    record: dict[str, Any] = {
        "change": per_output[worst],
        "per_output": per_output,
        "worst": worst,
        "worst_band": int(np.argmax(by_band[worst])),
        "by_band": np.max(np.stack(list(by_band.values())), axis=0),
        "factor": r2 / (r2 - 1.0),
        "modes_checked": int(check.modes.count),
        "modes_pair": (int(model.modes.count), int(check.modes.count)),
        "modes": int(model.modes.count),
        "k_modes": float(model.modes.wavenumber_limit),
    }
    record["estimate"] = record["change"] * record["factor"]
    return record


def _adopted(record: dict[str, Any], model, r2: float) -> None:
    """``record`` once the finer level of its pair is adopted: the same change estimates
    the finer level's error by ``1 / (r2 - 1)``."""
    record["factor"] = 1.0 / (r2 - 1.0)
    record["estimate"] = record["change"] * record["factor"]
    record["modes"] = int(model.modes.count)
    record["k_modes"] = float(model.modes.wavenumber_limit)


def _summary(record, refinements, f, band_idx, members, names, model, points):
    """The summary keys ``slab.convergence_*`` and the warnings of what was found."""
    warnings: list[str] = []
    label = {f"receiver[{j}]": f"receiver.{n}" for j, n in enumerate(names)}
    summary: dict[str, Any] = {
        "slab.convergence_refinements": refinements,
        "slab.convergence_check_frequencies_Hz": ", ".join(f"{x:g}" for x in f),
        "slab.convergence_metric": METRIC,
    }
    if band_idx is not None:
        summary["slab.convergence_check_bands_Hz"] = ", ".join(
            f"{float(bands.nominal_centre(b)):g}" for b in band_idx
        )
    if record:
        estimate_by_band = record["by_band"] * record["factor"]
        summary |= {
            "slab.convergence_dB": record["change"],
            "slab.convergence_error_estimate_dB": record["estimate"],
            "slab.convergence_worst_output": label.get(record["worst"], record["worst"]),
            "slab.convergence_modes_checked": record["modes_checked"],
            "slab.convergence_per_output_dB": ", ".join(
                f"{label.get(k, k)} {v:.3f}" for k, v in record["per_output"].items()
            ),
            "slab.convergence_by_band_dB": ", ".join(
                f"{_band_name(band_idx, i, f[members[i]])} {v:.3f}"
                for i, v in enumerate(record["by_band"])
            ),
        }
        if record["estimate"] > THRESHOLD_DB:
            bad = np.flatnonzero(estimate_by_band > THRESHOLD_DB)
            first = int(bad[0])
            vouched = None
            if first > 0:
                last = members[first - 1]
                vouched = (
                    float(bands.band_edges(bands.exact_centre(band_idx[first - 1]))[1])
                    if band_idx is not None
                    else float(f[last].max())
                )
            summary["slab.convergence_vouched_up_to_Hz"] = vouched if vouched else 0.0
            warnings.append(_warning(record, label, band_idx, f, members, refinements, vouched,
                                     model, points))  # fmt: skip
    return summary, warnings


#: ``summary.slab.convergence_metric``
METRIC = (
    "change against one refinement step (mode wavenumber limit x 1.5): slab.point_receptance, "
    "slab.receptance, track.receptance narrow band (largest |20 log10 ratio| over the check "
    "lines); each receiver by its third-octave band level of a unit rail force (mean "
    "|T|^2 over up to 5 lines of each check band), the quantity receiver.<name>.third_octave "
    "reads; convergence_dB is the largest change, convergence_error_estimate_dB its "
    "Richardson estimate (order 2)"
)


def _band_name(band_idx: np.ndarray | None, i: int, lines: np.ndarray) -> str:
    if band_idx is None:
        return f"{float(lines[0]):g} Hz"
    return f"{float(bands.nominal_centre(band_idx[i])):g} Hz band"


def _warning(record, label, band_idx, f, members, refinements, vouched, model, points) -> str:
    worst = record["worst"]
    i = record["worst_band"]
    band = _band_name(band_idx, i, f[members[i]])
    what = label.get(worst, worst)
    quantity = "third-octave band level" if worst.startswith("receiver[") else "value"
    text = (
        f"slab/ground truncation not converged: {what}'s {quantity} changes by "
        f"{record['change']:.2f} dB in the {band} between {record['modes_pair'][0]} and "
        f"{record['modes_pair'][1]} slab modes (one refinement step; the result uses "
        f"{record['modes']}, estimated error {record['estimate']:.2f} dB > {THRESHOLD_DB} dB) "
        f"after {refinements} refinement(s) within the bound of {MAX_MODES} modes"
        + (f"; the check bands up to {vouched:.3g} Hz are within it" if vouched else "")
    )
    if worst.startswith("receiver["):
        j = int(worst[len("receiver[") : -1])
        if not bool(model.on_slab(points[j : j + 1])[0]):
            text += (
                f". Cause: off the slab the response is the wave the slab's ground traction "
                f"radiates, at the ground's Rayleigh wavenumber (k_R {model.k_rayleigh:.3g} "
                f"rad/m at {model.design_frequency:g} Hz), which the traction's modes resolve "
                f"only up to about K_m / 1.3 (K_m {record['k_modes']:.3g} rad/m): higher "
                "bands need more slab modes than the bound allows"
            )
    return text
