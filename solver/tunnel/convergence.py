"""Convergence the tunnel result vouches for: one ring-mode refinement step at the
scenario's own outputs, and self-refinement up to a bounded cost (issue 11).

The PiP tunnel truncates the ring-mode sum at ``n_modes`` and, with it, the axial
wavenumber rule, whose end ``xi_max`` grows with ``2 n_modes / a``
(:meth:`solver.tunnel.model.TunnelModel._rule`): a point force on the lining excites
modes up to ``n ~ xi a``, so both truncations move together. One refinement step builds
the whole tunnel track again with ``ceil(MODE_STEP n_modes)`` ring modes (and so its
wider rule) and evaluates, exactly at up to 8 of the scenario's
grid frequencies (log-spaced, the top one included), every output the scenario reports
from the tunnel: ``tunnel.invert_receptance``, ``track.receptance`` (the rail point
receptance the interaction uses) and each receiver's displacement per unit rail force
(tunnel wall and ground surface, at their distance along the tunnel). The change is

    Delta = max |20 log10(|y_refined| / |y|)|   [dB]

(``summary.tunnel.convergence_dB``, between the count used,
``summary.tunnel.convergence_ring_modes``, and
``summary.tunnel.convergence_compared_ring_modes``). The modal sum of a point load on a
cylindrical shell converges like ``N^-2`` (the rate the partial sums of
:meth:`~solver.tunnel.model.TunnelModel.ring_modes_needed` show; measured on
tests/data/tunnel/tunnel_halfspace_tiny.json at 10-40 Hz, the invert receptance changes
by 0.545 dB from n <= 6 to n <= 9 and 0.212 dB from n <= 10 to n <= 15, ratio 2.6 against 2.8 for
``N^-2``), so the error of the
coarser level is estimated by Richardson's rule ``e = Delta r^2 / (r^2 - 1)`` with
``r`` the ratio of mode counts, and ``Delta / (r^2 - 1)`` for the finer
(``summary.tunnel.convergence_error_estimate_dB``). When ``e`` exceeds
``THRESHOLD_DB`` the finer level (already built for the check) is adopted and checked
again, at most ``MAX_REFINEMENTS`` times and never beyond ``MAX_RING_MODES``; then a
warning says so.

The axial wavenumber rule's panels (:func:`solver.tunnel.wavenumber.tunnel_quadrature`,
their width and geometric growth, and with them the track's own rule and the splines of
the wall and surface kernels onto it, :mod:`solver.tunnel.track`) are checked next, at
the settled ring-mode count, by the same rule with the panels ``RULE_STEP`` times
narrower (``refine``), adopted and checked again in the same way up to
``MAX_RULE_REFINE``: on the metro tunnel (30 ring modes) the default panels hold the
invert and track receptances within 0.02 dB but the wall and surface receivers move by
0.5-1.5 dB at 94 Hz and 2-7.6 dB at 200 Hz when the panels are refined 1.5-3 x (the
lightly damped lining/soil waves beyond the shear wavenumber, where the panels widen).
Keys: ``tunnel.convergence_ring_modes_*`` and ``tunnel.convergence_quadrature_*`` per
truncation, ``tunnel.convergence_dB`` and ``tunnel.convergence_error_estimate_dB`` the
larger of the two. References: Richardson & Gaunt (1927), Phil. Trans. R. Soc. A 226;
Roache (1998), Verification and Validation in Computational Science, ch. 5; the same
rule as the slab on the ground (:mod:`solver.slab_ground.convergence`).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

# the check frequencies are chosen as the slab model's are (up to 8, log-spaced)
from solver.slab_ground.convergence import check_frequencies
from solver.tunnel.track import TunnelTrack

#: the change (its Richardson estimate) above which the model refines itself [dB]
THRESHOLD_DB = 0.5
#: one refinement step: ring modes x MODE_STEP (rounded up)
MODE_STEP = 1.5
#: convergence order of the ring-mode sum at a point load (module docstring)
ORDER = 2.0
#: the bounded cost: at most this many refinements, no level beyond MAX_RING_MODES
MAX_REFINEMENTS = 2
MAX_RING_MODES = 120
#: one refinement step of the axial wavenumber rule (panels narrower by this factor,
#: :func:`solver.tunnel.wavenumber.tunnel_quadrature` ``refine``) and its bound
RULE_STEP = 1.5
MAX_RULE_REFINE = RULE_STEP**3 + 1e-9


def outputs(track: TunnelTrack, frequency: np.ndarray, receivers, x0: float) -> dict:
    """The tunnel track's reported quantities at ``frequency`` [Hz]: name -> complex
    (nf,) [m/N]; receivers per unit rail force at ``x0`` [m] (both rails)."""
    from solver.tunnel.series import _Receivers

    out = {
        "tunnel.invert_receptance": track.tunnel.invert_receptance(frequency),
        "track.receptance": track.transfer_receptance(frequency, x0, np.array([x0]))[:, 0],
    }
    if receivers:
        disp = _Receivers(track, receivers).surface_response(frequency, None, x0)
        for j, r in enumerate(receivers):
            out[f"receiver.{r.name}"] = disp[:, j]
    return out


def change_dB(a: dict[str, np.ndarray], b: dict[str, np.ndarray]) -> dict[str, float]:
    """Per output, ``max |20 log10(|b| / |a|)|`` over the frequencies [dB]."""
    out = {}
    for name, va in a.items():
        ratio = np.abs(b[name]) / np.maximum(np.abs(va), np.finfo(float).tiny)
        out[name] = float(np.max(np.abs(20.0 * np.log10(np.maximum(ratio, 1e-300)))))
    return out


def refined_modes(n_modes: int) -> int:
    """The ring-mode count of one refinement step."""
    return int(np.ceil(MODE_STEP * n_modes))


def _settle(
    build: Callable[[Any], TunnelTrack],
    level: Any,
    step: Callable[[Any], Any],
    ratio: Callable[[Any, Any], float],
    bound: Any,
    f: np.ndarray,
    receivers,
    x0: float,
    track: TunnelTrack,
    values: dict,
) -> tuple[TunnelTrack, dict, Any, dict[str, Any], int]:
    """One truncation's refinement loop (module docstring): ``build(level)`` a track,
    ``step(level)`` the next level, ``ratio(a, b)`` their refinement ratio ``r``;
    returns (track, its outputs, its level, the record of the last check, refinements)."""
    refinements = 0
    record: dict[str, Any] = {}
    while True:
        nxt = step(level)
        if nxt > bound:
            break
        check = build(nxt)
        values_next = outputs(check, f, receivers, x0)
        per_output = change_dB(values, values_next)
        worst = max(per_output, key=lambda k: per_output[k])
        r2 = ratio(level, nxt) ** ORDER
        delta = per_output[worst]
        record = {
            "change": delta,
            "per_output": per_output,
            "worst": worst,
            "estimate": delta * r2 / (r2 - 1.0),
            "compared": nxt,
        }
        if record["estimate"] <= THRESHOLD_DB or refinements >= MAX_REFINEMENTS:
            break
        # adopt the finer level (built for the check): the same pair estimates its error
        track, values, record["compared"], level = check, values_next, level, nxt
        refinements += 1
        record["estimate"] = delta / (r2 - 1.0)
        if record["estimate"] <= THRESHOLD_DB:
            break
    return track, values, level, record, refinements


def converge(
    make_track: Callable[[int, float], TunnelTrack],
    n_modes: int,
    frequency_grid: np.ndarray,
    receivers,
    x0: float,
) -> TunnelTrack:
    """The tunnel track at a ring-mode count and a wavenumber rule whose estimated
    errors are within ``THRESHOLD_DB``, or the finest the bounded cost allows (module
    docstring): the ring modes first (rule refinement 1), then the rule at that count.

    ``make_track(n, refine)`` builds the track with ``n`` ring modes (n = 0 .. n summed)
    and the axial wavenumber rule refined by ``refine``. The result carries
    ``convergence`` (summary entries) and ``warnings``.
    """
    f = check_frequencies(frequency_grid)
    track = make_track(n_modes, 1.0)
    values = outputs(track, f, receivers, x0)
    track, values, n_modes, ring, ring_steps = _settle(
        lambda n: make_track(n, 1.0),
        n_modes,
        refined_modes,
        lambda a, b: b / a,
        MAX_RING_MODES,
        f,
        receivers,
        x0,
        track,
        values,
    )
    track, values, refine, quad, quad_steps = _settle(
        lambda r: make_track(n_modes, r),
        1.0,
        lambda r: r * RULE_STEP,
        lambda a, b: b / a,
        MAX_RULE_REFINE,
        f,
        receivers,
        x0,
        track,
        values,
    )
    summary, warnings = _summary(f, n_modes, ring, ring_steps, refine, quad, quad_steps)
    track.convergence = summary
    track.warnings = list(getattr(track, "warnings", [])) + warnings
    return track


def _summary(f, n_modes, ring, ring_steps, refine, quad, quad_steps):
    """The summary keys ``tunnel.convergence_*`` and the warnings of the ring-mode check
    (``ring``, at ``n_modes``) and the quadrature check (``quad``, at ``refine``)."""
    warnings: list[str] = []
    summary: dict[str, Any] = {
        "tunnel.convergence_check_frequencies_Hz": ", ".join(f"{x:g}" for x in f),
        "tunnel.convergence_refinements": ring_steps + quad_steps,
        "tunnel.convergence_ring_modes": n_modes,
        "tunnel.convergence_ring_mode_refinements": ring_steps,
        "tunnel.convergence_quadrature_refine": refine,
        "tunnel.convergence_quadrature_refinements": quad_steps,
    }
    checks = []
    for key, name, rec, level, unit, steps in (
        ("ring_modes", "ring modes", ring, n_modes, "ring modes", ring_steps),
        (
            "quadrature",
            "axial wavenumber rule",
            quad,
            refine,
            "x the default panel density",
            quad_steps,
        ),
    ):
        if not rec:
            warnings.append(f"tunnel {name}: convergence not checked (refinement beyond bound)")
            continue
        checks.append((rec, key))
        summary |= {
            f"tunnel.convergence_{key}_dB": rec["change"],
            f"tunnel.convergence_{key}_error_estimate_dB": rec["estimate"],
            f"tunnel.convergence_{key}_compared": rec["compared"],
            f"tunnel.convergence_{key}_per_output_dB": ", ".join(
                f"{k} {v:.3f}" for k, v in rec["per_output"].items()
            ),
        }
        if rec["estimate"] > THRESHOLD_DB:
            warnings.append(
                f"tunnel {name} not converged: {rec['worst']} changes by "
                f"{rec['change']:.2f} dB between {level:g} and {rec['compared']:g} {unit} "
                f"(estimated error {rec['estimate']:.2f} dB > {THRESHOLD_DB} dB) after "
                f"{steps} refinement(s) (bound {MAX_REFINEMENTS})"
            )
    if checks:
        rec, key = max(checks, key=lambda c: c[0]["estimate"])
        summary |= {
            "tunnel.convergence_dB": max(c[0]["change"] for c in checks),
            "tunnel.convergence_error_estimate_dB": rec["estimate"],
            "tunnel.convergence_worst_output": f"{rec['worst']} ({key})",
        }
    return summary, warnings
