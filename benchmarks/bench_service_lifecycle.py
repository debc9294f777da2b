"""CPU of a test service's life (issue 15): its start, its idle cost, its stop.

    .venv/bin/python benchmarks/bench_service_lifecycle.py [--rounds 3] [--idle 20] TREE...

Each ``TREE`` is a checkout (this one, or another to compare: its ``tests.service`` and
``app`` are imported from there, in a child process per run). The trees take turns, so
that their figures are back to back under the same load. A run starts
``tests.service.Service`` (``railvib serve`` with its worker and beat, the settings of the
test suite's embedded service), then reads from ``/proc``:

- at health, the CPU of each process of the service (own and reaped children) [s];
- over ``--idle`` s with nothing submitted, the CPU it takes [% of a core];
- at its stop (SIGTERM, drain, exit), what its processes took after the idle window [s]
  (the reaped children's CPU of the run's process, less what ``/proc`` showed before).

Prints each run and the best (lowest) of each figure per tree; report ``uptime`` beside it.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

TICK = os.sysconf("SC_CLK_TCK")


def _stat(pid: int) -> list[str] | None:
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()
    except OSError:
        return None


def _tree(root: int) -> list[int]:
    """``root`` and its live descendants."""
    children: dict[int, list[int]] = {}
    for name in os.listdir("/proc"):
        if name.isdigit() and (fields := _stat(int(name))):
            children.setdefault(int(fields[1]), []).append(int(name))
    found, stack = [], [root]
    while stack:
        pid = stack.pop()
        found.append(pid)
        stack.extend(children.get(pid, ()))
    return found


def _cpu(pid: int) -> float:
    """utime + stime + cutime + cstime of ``pid`` [s] (0 once it is gone)."""
    fields = _stat(pid)
    return sum(int(x) for x in fields[11:15]) / TICK if fields else 0.0


def _role(pid: int) -> str:
    try:
        argv = Path(f"/proc/{pid}/cmdline").read_bytes().split(b"\0")
    except OSError:
        return "?"
    words = [a.decode() for a in argv]
    return next((w for w in ("serve", "worker", "beat") if w in words), "?")


def child(idle_s: float) -> None:
    """One run in this process (its ``sys.path`` starts with the tree under test)."""
    from tests.service import Service

    with tempfile.TemporaryDirectory() as d:
        svc = Service(Path(d), {"RAILVIB_BEAT_RELOAD_S": "0.5"})
        svc.start()
        time.sleep(1.0)  # the worker's pool child forked, the first sweep done
        at_health: dict[str, float] = {}
        pids = _tree(svc.proc.pid)
        for pid in pids:
            key = _role(pid)
            if key in at_health:
                key += " pool" if key == "worker" else "+"
            at_health[key] = _cpu(pid)
        before = sum(_cpu(p) for p in pids)
        time.sleep(idle_s)
        after = sum(_cpu(p) for p in _tree(svc.proc.pid))
        reaped = resource.getrusage(resource.RUSAGE_CHILDREN)
        svc.stop()
        done = resource.getrusage(resource.RUSAGE_CHILDREN)
    stop = done.ru_utime + done.ru_stime - reaped.ru_utime - reaped.ru_stime - after
    out = {"at_health": at_health, "idle_pct": (after - before) / idle_s * 100, "stop": stop}
    print(json.dumps(out))


def run_tree(tree: str, idle_s: float) -> dict:
    env = os.environ | {"PYTHONPATH": tree, "PYTHONDONTWRITEBYTECODE": ""}
    out = subprocess.run(
        [sys.executable, __file__, "--child", "--idle", str(idle_s)],
        cwd=tree, env=env, capture_output=True, text=True, check=True,
    )  # fmt: skip
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("trees", nargs="*")
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--idle", type=float, default=20.0, help="idle window [s]")
    parser.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        child(args.idle)
        return
    runs: dict[str, list[dict]] = {t: [] for t in args.trees}
    for _ in range(args.rounds):
        for tree in args.trees:
            r = run_tree(tree, args.idle)
            runs[tree].append(r)
            parts = ", ".join(f"{k} {v:.2f}" for k, v in r["at_health"].items())
            total = sum(r["at_health"].values())
            line = f"{tree}: at health {parts} (sum {total:.2f}) s; idle "
            print(line + f"{r['idle_pct']:.2f} % of a core; stop {r['stop']:.2f} s", flush=True)
    for tree, rs in runs.items():
        start = min(sum(r["at_health"].values()) for r in rs)
        idle = min(r["idle_pct"] for r in rs)
        stop = min(r["stop"] for r in rs)
        print(f"best of {len(rs)} {tree}: start {start:.2f} s, idle {idle:.2f} % of a core, "
              f"stop {stop:.2f} s")  # fmt: skip


if __name__ == "__main__":
    main()
