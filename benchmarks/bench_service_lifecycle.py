"""CPU of a test service's life (issue 15): its start, its idle cost, its stop.

    .venv/bin/python benchmarks/bench_service_lifecycle.py [--rounds 3] [--idle 20]
        [--stack embedded|redis_postgres] [--jobs N] TREE...

Each ``TREE`` is a checkout (this one, or another to compare: its ``tests.service`` and
``app`` are imported from there, in a child process per run). The trees take turns, so
that their figures are back to back under the same load. A run starts
``tests.service.Service`` (``railvib serve`` with its worker and beat, the settings of the
test suite's embedded service), then reads from ``/proc``:

- at health, the CPU of each process of the service (own and reaped children) [s];
- with ``--jobs N``: after each of N light jobs (``tests.service.light_scenario``, a seed
  of its own, one after another), the CPU each process took for it [s]: the first job's
  worker figure less the second's is what the worker imported for its first job;
- over ``--idle`` s with nothing submitted, the CPU it takes [% of a core];
- at its stop (SIGTERM, drain, exit), what its processes took after the idle window [s]
  (the reaped children's CPU of the run's process, less what ``/proc`` showed before).

``--stack redis_postgres``: the service on ``RAILVIB_TEST_REDIS`` (flushed) and a fresh
PostgreSQL schema, as ``tests/test_service_e2e.py``'s. Prints each run and the best
(lowest) of each figure per tree; report ``uptime`` beside it.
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


def _per_role(pids: list[int]) -> dict[str, float]:
    """The CPU of each process by its role; a worker's forked pool child is "worker pool"."""
    roles = {pid: _role(pid) for pid in pids}
    out: dict[str, float] = {}
    for pid in sorted(pids):
        key = roles[pid]
        fields = _stat(pid)
        if key == "worker" and fields and roles.get(int(fields[1])) == "worker":
            key = "worker pool"
        while key in out:
            key += "+"
        out[key] = _cpu(pid)
    return out


def _jobs(svc, n: int) -> list[dict[str, float]]:
    """The CPU per process of each of ``n`` light jobs, one after another."""
    import uuid

    from tests.service import light_scenario, wait_for

    rows = []
    with svc.client() as c:
        for _ in range(n):
            before = _per_role(_tree(svc.proc.pid))
            r = c.post("/v1/jobs", json=light_scenario(seed=uuid.uuid4().int % 2**31))
            job = wait_for(c, r.json()["id"])
            assert job["status"] == "succeeded", job
            after = _per_role(_tree(svc.proc.pid))
            rows.append({k: v - before.get(k, 0.0) for k, v in after.items()})
    return rows


def child(idle_s: float, stack: str, n_jobs: int) -> None:
    """One run in this process (its ``sys.path`` starts with the tree under test)."""
    from contextlib import ExitStack

    from tests.service import Service

    with tempfile.TemporaryDirectory() as d, ExitStack() as stack_:
        env = {"RAILVIB_BEAT_RELOAD_S": "0.5"}
        if stack == "redis_postgres":
            from tests.conftest import postgres_schema, redis_db

            env["RAILVIB_BROKER_URL"] = stack_.enter_context(redis_db())
            env["RAILVIB_DATABASE_URL"] = stack_.enter_context(postgres_schema())
        svc = Service(Path(d), env)
        svc.start()
        time.sleep(1.0)  # the worker's pool child forked, the first sweep done
        pids = _tree(svc.proc.pid)
        at_health = _per_role(pids)
        before = sum(_cpu(p) for p in pids)
        time.sleep(idle_s)
        after = sum(_cpu(p) for p in _tree(svc.proc.pid))
        jobs = _jobs(svc, n_jobs)
        after = sum(_cpu(p) for p in _tree(svc.proc.pid))
        reaped = resource.getrusage(resource.RUSAGE_CHILDREN)
        svc.stop()
        done = resource.getrusage(resource.RUSAGE_CHILDREN)
    stop = done.ru_utime + done.ru_stime - reaped.ru_utime - reaped.ru_stime - after
    out = {
        "at_health": at_health,
        "idle_pct": (after - before - sum(sum(j.values()) for j in jobs)) / idle_s * 100,
        "stop": stop,
        "jobs": jobs,
    }
    print(json.dumps(out))


def run_tree(tree: str, idle_s: float, stack: str, n_jobs: int) -> dict:
    env = os.environ | {"PYTHONPATH": tree, "PYTHONDONTWRITEBYTECODE": ""}
    out = subprocess.run(
        [sys.executable, __file__, "--child", "--idle", str(idle_s), "--stack", stack,
         "--jobs", str(n_jobs)],
        cwd=tree, env=env, capture_output=True, text=True, check=True,
    )  # fmt: skip
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("trees", nargs="*")
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--idle", type=float, default=20.0, help="idle window [s]")
    parser.add_argument("--stack", choices=("embedded", "redis_postgres"), default="embedded")
    parser.add_argument("--jobs", type=int, default=0, help="light jobs after the idle window")
    parser.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        child(args.idle, args.stack, args.jobs)
        return
    runs: dict[str, list[dict]] = {t: [] for t in args.trees}
    for _ in range(args.rounds):
        for tree in args.trees:
            r = run_tree(tree, args.idle, args.stack, args.jobs)
            runs[tree].append(r)
            parts = ", ".join(f"{k} {v:.2f}" for k, v in r["at_health"].items())
            total = sum(r["at_health"].values())
            line = f"{tree}: at health {parts} (sum {total:.2f}) s; idle "
            print(line + f"{r['idle_pct']:.2f} % of a core; stop {r['stop']:.2f} s", flush=True)
            for i, job in enumerate(r["jobs"], 1):
                parts = ", ".join(f"{k} {v:.2f}" for k, v in job.items())
                print(f"  job {i}: {parts} (sum {sum(job.values()):.2f}) s", flush=True)
    for tree, rs in runs.items():
        start = min(sum(r["at_health"].values()) for r in rs)
        idle = min(r["idle_pct"] for r in rs)
        stop = min(r["stop"] for r in rs)
        jobs = [min(sum(r["jobs"][i].values()) for r in rs) for i in range(args.jobs)]
        shown = "".join(f", job {i} {c:.2f} s" for i, c in enumerate(jobs, 1))
        print(f"best of {len(rs)} {tree}: start {start:.2f} s, idle {idle:.2f} % of a core, "
              f"stop {stop:.2f} s{shown}")  # fmt: skip


if __name__ == "__main__":
    main()
