"""CPU of the slab/ground model's convergence check, and of whole tram scenarios by stage.

Default mode, for the tram scenarios: the plain model (no check) solved on its internal
grid with the receivers (what the result's series need), then the check alone
(``solver.slab_ground.convergence.converge``: the levels, the outputs at the check
frequencies, refinements), with its summary, and beside it the check with every parity
class solved at the refined level (``SlabGround.solve_only`` off: a load at the slab
centre excites only the x-even classes) and how far its convergence figures are. CPU
seconds (``time.process_time``), so the figures mean something on a loaded machine;
state ``uptime`` beside them.

    OPENBLAS_NUM_THREADS=1 .venv/bin/python benchmarks/bench_slab_convergence.py [--profile]

``--stages``: each scenario (default the two tram ones and ``slab_track_flat_300kmh``)
runs whole (``solver.chain.run``) in a child process of its own; printed are the CPU of
each stage of the chain (the time between its progress message and the next), the
child's total CPU (user + sys) and its peak memory (max RSS). ``--save DIR`` keeps every
series array and summary value (``DIR/<name>.npz``); ``--compare DIR`` prints, per
scenario, how far this run is from the saved one: per series ``max |a - b| / max |a|``,
per numeric summary value ``|a - b| / |a|``, and any text or key that differs. Run the
same command on the old and the new code (``PYTHONPATH=<old checkout>`` for the old) to
measure a change and prove what it leaves unchanged:

    OPENBLAS_NUM_THREADS=1 .venv/bin/python benchmarks/bench_slab_convergence.py --stages \\
        [--names ...] [--save DIR] [--compare DIR]
"""

from __future__ import annotations

import argparse
import cProfile
import json
import os
import pstats
import re
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from app.schema import load_scenario, solver_scenario
from solver.slab_ground import build_slab_on_ground

SHARED = Path("/work/shared/scenarios")
NAMES = ("tram_slab_soft_ground", "tram_slab_stiff_ground_stiff_pad")
STAGE_NAMES = (*NAMES, "slab_track_flat_300kmh")
#: a change above this (relative) is reported as such by ``--compare``
TOLERANCE = 1e-8


def _solve(model, scenario) -> None:
    f = scenario.analysis.frequencies
    x0 = scenario.analysis.track_position
    model.transfer_receptance(f, x0, np.array([x0]))
    model.rail_line_point_receptance(f, x0)
    points = np.array([[r.x, r.y] for r in scenario.receivers])
    model.surface_response(f, points)


def check_only(names, profile: bool) -> None:
    """The default mode (module docstring)."""
    for name in names:
        sc = solver_scenario(load_scenario(SHARED / f"{name}.json"))
        t0 = time.process_time()
        plain = build_slab_on_ground(sc, check_convergence=False)
        _solve(plain, sc)
        t_plain = time.process_time() - t0
        prof = cProfile.Profile() if profile else None
        t0 = time.process_time()
        if prof:
            prof.enable()
        checked = build_slab_on_ground(sc)
        if prof:
            prof.disable()
        t_check = time.process_time() - t0
        every, t_every = _every_class(sc)
        moved = max(
            (
                abs(v - every.convergence[k]) / abs(v) if v else abs(every.convergence[k])
                for k, v in checked.convergence.items()
                if isinstance(v, float)
            ),
            default=0.0,
        )
        print(
            f"{name}: plain model + internal solve {t_plain:.1f} s CPU "
            f"({plain.modes.count} modes); check {t_check:.1f} s CPU, with every parity "
            f"class solved at the check level (no SlabGround.solve_only) {t_every:.1f} s; "
            f"largest relative difference of the convergence figures {moved:.1e}"
        )
        for k, v in checked.convergence.items():
            print(f"  {k}: {v}")
        for w in checked.warnings:
            print(f"  warning: {w}")
        if prof:
            pstats.Stats(prof).sort_stats("cumulative").print_stats(18)


def _every_class(scenario):
    """The checked model and its CPU [s] with ``SlabGround.solve_only`` off: the refined
    level solves every parity class (the plain reference of the symmetric load's cut)."""
    from solver.slab_ground.slab import SlabGround

    real = SlabGround.solve_only
    SlabGround.solve_only = lambda self, x_load, nf: False  # type: ignore[method-assign]
    try:
        t0 = time.process_time()
        model = build_slab_on_ground(scenario)
        return model, time.process_time() - t0
    finally:
        SlabGround.solve_only = real  # type: ignore[method-assign]


# -- whole scenarios by stage ----------------------------------------------------------


def _stage_key(message: str) -> str:
    """A progress message without its numbers ("kernels, 1752 taps" -> "kernels, # taps")."""
    return re.sub(r"\d+(\.\d+)?", "#", message)


def run_one(name: str, save: str | None, profile: bool) -> None:
    """One scenario through ``solver.chain.run`` (in the child): CPU per stage."""
    from solver.chain import run

    scenario = solver_scenario(load_scenario(SHARED / f"{name}.json"))
    stages: dict[str, float] = {}
    last = [time.process_time(), "start"]

    def progress(fraction: float, message: str) -> None:
        now = time.process_time()
        key = _stage_key(last[1])
        stages[key] = stages.get(key, 0.0) + now - last[0]
        last[0], last[1] = now, message

    prof = cProfile.Profile() if profile else None
    if prof:
        prof.enable()
    result = run(scenario, progress)
    if prof:
        prof.disable()
    progress(1.0, "end")
    for key, cpu in stages.items():
        if cpu >= 0.05:
            print(f"    {cpu:7.1f} s  {key}")
    if prof:
        pstats.Stats(prof).sort_stats("cumulative").print_stats(30)
    if save:
        arrays = {f"series/{s.name}": np.asarray(s.values) for s in result.series}
        summary = {k: v for k, v in result.summary.items() if isinstance(v, str | int | float)}
        arrays["summary"] = np.array(json.dumps(summary))
        arrays["warnings"] = np.array(json.dumps(result.warnings))
        np.savez(Path(save) / f"{name}.npz", **arrays)


def _relative(a: np.ndarray, b: np.ndarray) -> float:
    """``max |a - b| / max |a|`` (0 when both vanish)."""
    scale = float(np.max(np.abs(a))) if a.size else 0.0
    diff = float(np.max(np.abs(a - b))) if a.size else 0.0
    return diff / scale if scale > 0 else diff


def compare(name: str, reference: Path, new: Path) -> None:
    """Print how far ``new`` is from ``reference`` (module docstring)."""
    old_npz, new_npz = np.load(reference), np.load(new)
    rows = []
    for key in sorted(set(old_npz.files) | set(new_npz.files)):
        if key in ("summary", "warnings"):
            continue
        if key not in old_npz.files or key not in new_npz.files:
            print(f"    only in {'new' if key in new_npz.files else 'reference'}: {key}")
            continue
        a, b = old_npz[key], new_npz[key]
        if a.shape != b.shape:
            print(f"    {key}: shape {a.shape} -> {b.shape}")
            continue
        rows.append((_relative(a, b), key))
    old_s = json.loads(str(old_npz["summary"]))
    new_s = json.loads(str(new_npz["summary"]))
    for key in sorted(set(old_s) | set(new_s)):
        a, b = old_s.get(key), new_s.get(key)
        if (
            isinstance(a, bool)
            or isinstance(b, bool)
            or not (isinstance(a, int | float) and isinstance(b, int | float))
        ):
            if a != b:
                print(f"    summary {key}: {a!r} -> {b!r}")
            continue
        rows.append((abs(a - b) / abs(a) if a else abs(b), f"summary {key}"))
    if json.loads(str(old_npz["warnings"])) != json.loads(str(new_npz["warnings"])):
        print("    warnings differ")
    rows.sort(reverse=True)
    above = [r for r in rows if r[0] > TOLERANCE]
    print(
        f"    {len(rows)} arrays and numbers compared; largest relative change "
        f"{rows[0][0]:.2e} ({rows[0][1]}); {len(above)} above {TOLERANCE:g}"
    )
    for value, key in above[:20]:
        print(f"      {value:.2e}  {key}")


def stages(names, save: str | None, reference: str | None, profile: bool) -> None:
    """The ``--stages`` mode: one child process per scenario (module docstring)."""
    out_dir = save
    if reference and not save:
        import tempfile

        out_dir = tempfile.mkdtemp(prefix="bench_slab_")
    for name in names:
        print(f"{name}:", flush=True)
        cmd = [sys.executable, __file__, "--one", name]
        if out_dir:
            cmd += ["--save", out_dir]
        if profile:
            cmd.append("--profile")
        child = subprocess.Popen(cmd)
        _, status, usage = os.wait4(child.pid, 0)
        child.returncode = os.waitstatus_to_exitcode(status)
        print(
            f"  total {usage.ru_utime + usage.ru_stime:.1f} s CPU (user {usage.ru_utime:.1f}, "
            f"sys {usage.ru_stime:.1f}), peak memory {usage.ru_maxrss / 1024:.0f} MiB, "
            f"exit {child.returncode}; load {os.getloadavg()[0]:.2f}",
            flush=True,
        )
        if reference and out_dir and child.returncode == 0:
            compare(name, Path(reference) / f"{name}.npz", Path(out_dir) / f"{name}.npz")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--profile", action="store_true")
    ap.add_argument("--names", nargs="+")
    ap.add_argument("--stages", action="store_true", help="whole scenarios, CPU by stage")
    ap.add_argument("--save", help="directory for the series and summaries (--stages)")
    ap.add_argument("--compare", help="directory of a saved run to compare with (--stages)")
    ap.add_argument("--one", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.one:
        run_one(args.one, args.save, args.profile)
    elif args.stages:
        stages(args.names or list(STAGE_NAMES), args.save, args.compare, args.profile)
    else:
        check_only(args.names or list(NAMES), args.profile)


if __name__ == "__main__":
    main()
