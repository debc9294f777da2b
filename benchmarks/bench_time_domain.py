"""Time-domain loop: steps per second of the fast loop against the direct reference.

Run: ``.venv/bin/python benchmarks/bench_time_domain.py [--quick]``

One wheel (quarter bogie, Hertz contact, 2 mm fresh flat) on the discretely supported
ballasted track of ``ballasted_flat_300kmh`` at 50 kHz (8 kernel positions per sleeper
bay), for 1e4, 1e5 and 1e6 steps; and a half car (four wheels coupled through the
track) on the continuous slab track of ``metro_slab_steel_wheel``. The kernels are built
once per vehicle (their cost is printed apart); the loops run on slices of one
prepared run. The direct reference (O(N L), compiled too) is timed at 1e4 and 1e5
steps; its 1e6 figure is extrapolated linearly from 1e5 (marked "extrap.").
Peak memory is the tracemalloc peak of numpy allocations during the loop.

``--e2e TREE [TREE ...]``: instead, ``railvib run ballasted_flat_300kmh.json`` end to end
in each worktree (e.g. ``/work/main /work/wt-td``: before and after in one run), one
after the other, with the child's CPU time (user + system, ``resource.getrusage``), its
wall time and steps per CPU second: the shared scenario (30 m at 300 km/h and 50 kHz,
18 000 steps) and the same over 333.33 m (2 x 10^5 steps, issue 11's figure).

``--compare TREE [TREE ...]`` (e.g. ``/work/main .``): everything issue 11 measures, each
tree in turn in one run: the loop's steps per CPU second (one wheel, 10^5 steps, the
best of three; in a child process of that tree's ``.venv`` importing its ``solver``,
``--loop-only --tree TREE``), ``railvib run`` end to end as ``--e2e``, and the start-up
of a small frequency-domain run (``metro_slab_steel_wheel``: CPU before the solver and
in all, :mod:`bench_startup`). Report ``uptime`` beside the figures. ``--repeat N`` (with
``--e2e`` or ``--compare``): the end-to-end runs N times, trees in turn, the least CPU
time of each (on a loaded machine single runs scatter by +-20 %).
"""

from __future__ import annotations

import dataclasses
import sys
import time
import tracemalloc
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parents[1]
# --tree ROOT: import that checkout's app and solver (the loop of another branch)
ROOT = Path(sys.argv[sys.argv.index("--tree") + 1]).resolve() if "--tree" in sys.argv else HERE
sys.path.insert(0, str(ROOT))

from app.schema import load_scenario, solver_scenario  # noqa: E402
from solver.time_domain.loop import Problem, run_direct, run_fast  # noqa: E402
from solver.time_domain.simulate import prepare  # noqa: E402
from solver.track import build_track  # noqa: E402
from solver.vehicle import build_vehicle  # noqa: E402

SCENARIOS = HERE.parent / "shared" / "scenarios"
#: issue 11's end-to-end run: ballasted_flat_300kmh over this length (2 x 10^5 steps)
LONG_TRACK = "333.33 m"


def _scenario(name: str, n_steps: int, sample_rate: float | None = None):
    sc = solver_scenario(load_scenario(SCENARIOS / f"{name}.json"))
    fs = sample_rate or sc.analysis.time_domain.sample_rate
    td = dataclasses.replace(
        sc.analysis.time_domain,
        enabled=True,
        sample_rate=fs,
        contact="hertz",
        track_length=None,
        duration=n_steps / fs,
    )
    return dataclasses.replace(sc, analysis=dataclasses.replace(sc.analysis, time_domain=td))


def _slice(problem: Problem, n: int) -> Problem:
    cut = {k: getattr(problem, k)[:, :n] for k in ("p1", "p2", "w1", "w2", "stat", "roughness")}
    return dataclasses.replace(problem, **cut)


def _timed(fn, problem, memory: bool = True):
    """Wall time of one run, then peak traced memory of a second run (tracemalloc slows
    every allocation, so it must not run while timing)."""
    t0 = time.perf_counter()
    out = fn(problem)
    elapsed = time.perf_counter() - t0
    if not memory:
        return out, elapsed, 0
    tracemalloc.start()
    fn(problem)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    return out, elapsed, peak


def bench(label: str, problem: Problem, sizes, direct_max: int) -> None:
    taps = problem.taps
    print(f"\n{label}: kernels {taps.shape} (wheels x wheels x positions x taps)")
    print(f"{'steps':>9} {'fast steps/s':>14} {'direct steps/s':>16} {'speed-up':>9}"
          f" {'fast peak MB':>13} {'max |dF|/F':>11}")  # fmt: skip
    small = _slice(problem, 2000)
    run_fast(small)  # compile (cached by numba)
    run_direct(small)
    direct_rate = None
    for n in sizes:
        p = _slice(problem, n)
        fast, t_fast, peak = _timed(run_fast, p)
        mark, diff = "", float("nan")
        if n <= direct_max:
            direct, t_direct, _ = _timed(run_direct, p, memory=False)
            direct_rate = n / t_direct
            scale = np.max(np.abs(direct.force + problem.static_loads[:, None]))
            diff = float(np.max(np.abs(fast.force - direct.force)) / scale)
        else:
            mark = " extrap."
        print(f"{n:>9d} {n / t_fast:>14.3g} {direct_rate:>16.3g}{mark:8s} "
              f"{(n / t_fast) / direct_rate:>8.1f} {peak / 1e6:>13.1f} {diff:>11.1e}")  # fmt: skip


def _child_cpu(command: list[str], tree: str | None = None) -> tuple[float, float, str]:
    """CPU seconds (user + system) and wall seconds of a child process, its stdout;
    ``tree``: the child imports that checkout's ``app`` and ``solver`` (``PYTHONPATH``:
    a worktree's ``.venv`` may be a link to another's, whose editable install points
    there)."""
    import os
    import resource
    import subprocess

    env = dict(os.environ)
    if tree is not None:
        env["PYTHONPATH"] = str(Path(tree).resolve())
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    out = subprocess.run(command, check=True, env=env, capture_output=True,
                         text=True).stdout  # fmt: skip
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return cpu, wall, out


def _long_scenario(folder: Path) -> Path:
    """ballasted_flat_300kmh over :data:`LONG_TRACK` (a copy in ``folder``)."""
    import json

    doc = json.loads((SCENARIOS / "ballasted_flat_300kmh.json").read_text())
    doc["analysis"]["time_domain"]["track_length"] = LONG_TRACK
    path = folder / "ballasted_flat_300kmh_long.json"
    path.write_text(json.dumps(doc))
    return path


def end_to_end(trees: list[str], repeat: int = 1) -> None:
    """CPU and wall time of ``railvib run`` of ballasted_flat_300kmh in each tree; with
    ``repeat`` > 1 the trees run in turn that many times and the least CPU time (and its
    run's wall time) is printed (the machine is shared)."""
    import json
    import tempfile

    folder = Path(tempfile.mkdtemp())
    runs = [("30 m", SCENARIOS / "ballasted_flat_300kmh.json"),
            (LONG_TRACK, _long_scenario(folder))]  # fmt: skip
    print(f"{'railvib run ballasted_flat_300kmh':<34} {'CPU s':>7} {'wall s':>7} {'steps':>7}"
          f" {'steps/CPU s':>12}" + (f"  (least of {repeat})" if repeat > 1 else ""))  # fmt: skip
    for label, scenario in runs:
        best: dict[str, tuple[float, float, int]] = {}
        for _ in range(repeat):
            for tree in trees:
                out = folder / "result.json"
                cpu, wall, _ = _child_cpu([str(Path(tree) / ".venv" / "bin" / "railvib"), "run",
                                           str(scenario), "-o", str(out), "-q"], tree)  # fmt: skip
                steps = json.loads(out.read_text())["summary"].get("time_domain_steps", 0)
                if tree not in best or cpu < best[tree][0]:
                    best[tree] = (cpu, wall, steps)
        for tree in trees:
            cpu, wall, steps = best[tree]
            name = f"{label}, {tree}"
            print(f"{name:<34} {cpu:>7.2f} {wall:>7.2f} {steps:>7d} {steps / cpu:>12.3g}",
                  flush=True)  # fmt: skip


def loop_only() -> None:
    """The one-wheel loop's steps per CPU second (best of three runs of 10^5 steps) with
    this process's ``solver`` (``--tree``), as one line ``loop_steps_per_s N``."""
    n = 10**5
    sc = _scenario("ballasted_flat_300kmh", n)
    prep = prepare(sc, build_track(sc.track), build_vehicle(sc.vehicle))
    run_fast(_slice(prep.problem, 2000))  # compile or load the cache
    best = 0.0
    for _ in range(3):
        t0 = time.process_time()
        run_fast(prep.problem)
        best = max(best, n / (time.process_time() - t0))
    print(f"loop_steps_per_s {best:.4g}")


def compare(trees: list[str], repeat: int = 1) -> None:
    """Loop, end-to-end and start-up figures of each tree, one after the other."""
    print(f"{'loop (one wheel, 1e5 steps)':<34} {'steps/CPU s':>12}")
    for tree in trees:
        python = str(Path(tree) / ".venv" / "bin" / "python")
        _, _, out = _child_cpu([python, __file__, "--loop-only", "--tree", tree])
        rate = float(out.split("loop_steps_per_s")[1].split()[0])
        print(f"{tree:<34} {rate:>12.3g}", flush=True)
    print()
    end_to_end(trees, repeat)
    print(f"\n{'start-up: railvib run metro_slab_steel_wheel (FD)':<50} {'CPU s':>7}")
    small = SCENARIOS / "metro_slab_steel_wheel.json"
    for tree in trees:
        python = str(Path(tree) / ".venv" / "bin" / "python")
        cpu, _, out = _child_cpu([python, str(HERE / "benchmarks" / "bench_startup.py"),
                                  str(Path(tree).resolve()), str(small)])  # fmt: skip
        print(f"{out.strip()}\n{'  child CPU (user + sys)':<50} {cpu:>7.2f}", flush=True)


def main() -> None:
    repeat = 1
    if "--repeat" in sys.argv:  # --repeat N: end-to-end runs, the least of N each
        at = sys.argv.index("--repeat")
        repeat = int(sys.argv[at + 1])
        del sys.argv[at : at + 2]
    if "--e2e" in sys.argv:
        end_to_end(sys.argv[sys.argv.index("--e2e") + 1 :], repeat)
        return
    if "--compare" in sys.argv:
        compare(sys.argv[sys.argv.index("--compare") + 1 :], repeat)
        return
    if "--loop-only" in sys.argv:
        loop_only()
        return
    quick = "--quick" in sys.argv
    n_max = 10**5 if quick else 10**6
    sizes = [10**4, 10**5] + ([] if quick else [10**6])

    sc = _scenario("ballasted_flat_300kmh", n_max)
    t0 = time.perf_counter()
    prep = prepare(sc, build_track(sc.track), build_vehicle(sc.vehicle))
    print(f"one wheel, discrete ballasted track: set-up {time.perf_counter() - t0:.1f} s")
    bench("one wheel, Hertz, discrete supports, 50 kHz", prep.problem, sizes, 10**5)

    n_half = 10**5 if quick else 3 * 10**5
    sc = _scenario("metro_slab_steel_wheel", n_half, sample_rate=20e3)
    # the half car's figure has always been on the track's viscous version
    from tests.viscous import viscous_track

    sc = dataclasses.replace(sc, track=viscous_track(sc.track)[0])
    t0 = time.perf_counter()
    prep = prepare(sc, build_track(sc.track), build_vehicle(sc.vehicle))
    print(f"\nhalf car, continuous slab track: set-up {time.perf_counter() - t0:.1f} s")
    bench("half car (4 wheels), Hertz, continuous slab track, 20 kHz", prep.problem,
          [10**4, n_half], 10**4)  # fmt: skip


if __name__ == "__main__":
    main()
