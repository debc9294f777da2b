"""Where the CPU time of ``railvib run`` goes for a time-domain scenario (issue 11).

    .venv/bin/python benchmarks/bench_e2e_stages.py [--long] [--repeat N] [--scenario NAME]
        TREE [TREE ...]

e.g. ``/work/main /work/wt-e2e``: before and after in one run. Each tree in turn, in a
child process of that tree's ``.venv`` importing its ``app`` and ``solver``
(``--child TREE SCENARIO``), runs ``railvib run ballasted_flat_300kmh.json`` (``--long``:
over 333.33 m, 2 x 10^5 steps, as :mod:`bench_time_domain`'s end-to-end figure; ``--scenario
NAME``: another shared scenario, e.g. ``slab_track_flat_300kmh``) with the
model chain's parts wrapped by CPU timers (``time.process_time``, user + system of the
process): the imports before the chain and the scenario's validation, the causal fit
(``fit_track``: vector fitting), the moving kernels (``fitted_kernel_family``, with the
first compiled call's loading of numba; in them the track's exact receptances and
their residues), the static state, the loop (``run_fast``), the pad/sleeper forces
(``time_domain_seat_forces``), the rest of the chain, the result document and its JSON,
and apart the numba dispatches (cache loads, inside the kernels and the loop). Like
``railvib run``, the child takes one BLAS thread unless the environment sets another
number (:mod:`app.blas_threads`; its imports load numpy before ``app.cli.main``). The
parts are exclusive except where indented (inside the one above). The trees run in
turn ``N`` times (default 3) and each part's least CPU time is reported (the machine is
shared: report ``uptime`` beside the figures).
"""

from __future__ import annotations

import functools
import importlib
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parents[1]
SCENARIOS = HERE.parent / "shared" / "scenarios"

#: (label, module, function, indent): the timed parts, in report order
PARTS = [
    ("validation (units, schema)", "app.cli", "_load", 0),
    ("model chain", "solver.chain", "run", 0),
    ("frequency domain (core)", "solver.chain", "_core", 1),
    ("time domain: prepare", "solver.time_domain.simulate", "prepare", 1),
    ("causal fit (fit_track)", "solver.time_domain.simulate", "fit_track", 2),
    ("moving kernels", "solver.time_domain.simulate", "fitted_kernel_family", 2),
    ("track receptances", "solver.time_domain.moving", "receptances", 3),
    ("residues (fit_discrete)", "solver.time_domain.moving", "fit_discrete", 3),
    ("residues (one basis)", "solver.time_domain.moving", "_FixedConstantFit.residues", 3),
    ("static state", "solver.time_domain.simulate", "_static_state", 2),
    ("loop (run_fast)", "solver.time_domain.simulate", "run_fast", 1),
    ("force spectrum", "solver.time_domain.simulate", "dynamic_force_bands", 1),
    ("seat forces", "solver.track.seat_forces", "time_domain_seat_forces", 1),
    ("metrics", "solver.chain", "_metrics", 1),
    ("result document", "app.documents", "document_from_result", 0),
    ("result JSON", "app.cli", "result_json", 0),
    # the kernels' first calls in the process (solver.compile_lock: their cached machine
    # code loaded, ~0.02-0.06 s each; before compile_lock.load_cached numba's first load
    # refreshed its typing and target registries, ~0.25 s more): inside the parts above
    # that make the calls (the moving kernels' lattice sums, the loop). compile_lock's
    # kernels take their first call there, not in numba's Dispatcher._compile_for_args
    ("numba dispatches (cache loads)", "solver.compile_lock", "compile_once", 0),
]


def child(tree: str, scenario: str) -> None:
    """Run the scenario with :data:`PARTS` timed; print one JSON line of CPU seconds."""
    t_start = time.process_time()
    sys.path.insert(0, tree)
    # one BLAS thread unless the environment says otherwise, as railvib run sets before
    # anything loads numpy (app.cli.main); the imports below load it before main runs
    from app.blas_threads import default_to_one

    default_to_one()
    spent: dict[str, float] = {}

    def timed(label, fn):
        @functools.wraps(fn)
        def wrapper(*args, **kwargs):
            t0 = time.process_time()
            try:
                return fn(*args, **kwargs)
            finally:
                spent[label] = spent.get(label, 0.0) + time.process_time() - t0

        return wrapper

    import app.cli

    assert app.cli.__file__.startswith(tree), app.cli.__file__
    for label, module, name, _ in PARTS:
        owner = importlib.import_module(module)
        *path, attr = name.split(".")  # "Class.method" wraps the method on the class
        for part in path:
            owner = getattr(owner, part, None)
        if not hasattr(owner, attr):
            continue  # a part this tree does not have (an older or newer tree): 0
        setattr(owner, attr, timed(label, getattr(owner, attr)))
    spent["imports (before the run)"] = time.process_time() - t_start
    out = Path(tempfile.mkdtemp()) / "result.json"
    sys.argv = ["railvib", "run", scenario, "-o", str(out), "-q"]
    app.cli.main()
    spent["total"] = time.process_time()
    spent["steps"] = json.loads(out.read_text())["summary"].get("time_domain_steps", 0)
    print(json.dumps(spent))


def _long_scenario(name: str) -> str:
    doc = json.loads((SCENARIOS / f"{name}.json").read_text())
    doc["analysis"]["time_domain"]["track_length"] = "333.33 m"
    path = Path(tempfile.mkdtemp()) / f"{name}_long.json"
    path.write_text(json.dumps(doc))
    return str(path)


def main() -> None:
    if sys.argv[1] == "--child":
        child(sys.argv[2], sys.argv[3])
        return
    args = sys.argv[1:]
    long = "--long" in args
    repeat = int(args[args.index("--repeat") + 1]) if "--repeat" in args else 3
    name = args[args.index("--scenario") + 1] if "--scenario" in args else "ballasted_flat_300kmh"
    trees = [t for i, t in enumerate(args) if not t.startswith("--")
             and (i == 0 or args[i - 1] not in ("--repeat", "--scenario"))]  # fmt: skip
    scenario = _long_scenario(name) if long else str(SCENARIOS / f"{name}.json")
    rows: list[dict[str, float]] = [{} for _ in trees]
    for _ in range(repeat):  # the trees in turn, each part's least CPU time over the rounds
        for row, tree in zip(rows, trees, strict=True):
            python = str(Path(tree) / ".venv" / "bin" / "python")
            out = subprocess.run(
                [python, __file__, "--child", str(Path(tree).resolve()), scenario],
                check=True, capture_output=True, text=True,
            ).stdout  # fmt: skip
            for key, value in json.loads(out.strip().splitlines()[-1]).items():
                row[key] = min(row.get(key, float("inf")), value)
    print(f"railvib run {name}{' over 333.33 m' if long else ''}: CPU s, "
          f"least of {repeat} runs each")  # fmt: skip
    print(f"{'part':<34}" + "".join(f"{Path(t).name:>12}" for t in trees))
    labels = [("imports (before the run)", 0)] + [(p[0], p[3]) for p in PARTS]
    for label, indent in labels + [("total", 0)]:
        name = "  " * indent + label
        print(f"{name:<34}" + "".join(f"{r.get(label, 0.0):>12.2f}" for r in rows))
    print(f"{'steps per CPU s, end to end':<34}"
          + "".join(f"{r['steps'] / r['total']:>12.3g}" for r in rows))  # fmt: skip


if __name__ == "__main__":
    main()
