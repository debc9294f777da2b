"""Shared fixtures: the shared scenarios, a private data directory, the real services.

The Redis and PostgreSQL of this machine (127.0.0.1:6379, 127.0.0.1:5432, database
``test``) are used for real; under CI (``CI=true``) their absence is a failure, elsewhere
the tests that need them are skipped with the reason.

Under ``pytest-xdist`` (``make test`` runs ``-n 2``) every process has its own data
directory and each PostgreSQL user gets a schema of its own; the one Redis database
(``RAILVIB_TEST_REDIS``) is flushed by its users, so every test that uses it is put in the
xdist group ``redis`` and all of them run in one worker process, one after another
(``--dist loadgroup``). Markers: ``service`` (starts a real server and worker), ``slow``
(over ~5 s alone); the default run is the whole suite.
"""

from __future__ import annotations

import json
import os
import re
import resource
import socket
import tempfile
import time
import uuid
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import pytest

from app.proc_tree import children_files

# One BLAS thread per process, set before numpy is imported (xdist workers, the services
# and the CLI runs of the tests inherit it): ``make test`` runs two test processes, each
# with its service, on two cores, and OpenBLAS's own threads on the solver's small matrix
# products cost ~30x the CPU when the cores are busy (a (10, 109, 124) stacked product:
# 3.6 ms of CPU with one thread, 118 ms with two, on this machine under load).
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

# Settings are read once per process: point the embedded default at a private folder
# before any app module is imported. Every process gets its own: the xdist workers inherit
# the controller's environment, so a folder this suite chose (marked in
# RAILVIB_TESTS_DATA_DIR) is replaced, while a RAILVIB_DATA_DIR the user set is kept.
if os.environ.get("RAILVIB_DATA_DIR", "") in ("", os.environ.get("RAILVIB_TESTS_DATA_DIR")):
    _DATA = tempfile.mkdtemp(prefix="railvib-tests-")
    os.environ["RAILVIB_DATA_DIR"] = os.environ["RAILVIB_TESTS_DATA_DIR"] = _DATA
os.environ.setdefault("NUMBA_CACHE_DIR", str(Path(tempfile.gettempdir()) / "railvib-numba"))

ROOT = Path(__file__).resolve().parents[1]


def shared_folder() -> Path:
    """The project's shared folder (CONTRACT.md, scenarios/, scenarios-next/, tools/):
    ``RAILVIB_SHARED_DIR`` if set; else ``../shared`` beside the checkout; else, for a
    clone of a local checkout (``git clone /path/to/checkout``, CI's fresh clone in a
    temporary folder), the ``shared`` folder beside the checkout it was cloned from."""
    if env := os.environ.get("RAILVIB_SHARED_DIR"):
        return Path(env)
    beside = ROOT.parent / "shared"
    if beside.is_dir():
        return beside
    import subprocess

    try:
        origin = subprocess.run(
            ["git", "-C", str(ROOT), "config", "--get", "remote.origin.url"],
            capture_output=True, text=True, timeout=10,
        ).stdout.strip()  # fmt: skip
    except (OSError, subprocess.SubprocessError):
        origin = ""
    if origin.startswith("file://"):
        origin = origin[len("file://") :]
    if origin and "://" not in origin and not re.match(r"^[\w.-]+@", origin):
        local = (ROOT / origin).resolve().parent / "shared"  # relative urls from ROOT
        if local.is_dir():
            return local
    return beside


SHARED = shared_folder()
os.environ.setdefault("RAILVIB_SHARED_DIR", str(SHARED))  # for the suite's own processes
SCENARIOS = SHARED / "scenarios"
TESTS_DATA_DIR = Path(__file__).parent / "data"
PG_BASE_URL = os.environ.get("RAILVIB_TEST_POSTGRES", "postgresql://postgres@127.0.0.1:5432/test")
REDIS_URL = os.environ.get("RAILVIB_TEST_REDIS", "redis://127.0.0.1:6379/15")


def scenario_paths() -> list[Path]:
    return sorted(SCENARIOS.glob("*.json"))


def load_raw(name: str) -> dict:
    """A shared scenario document as written (unit strings)."""
    return json.loads((SCENARIOS / f"{name}.json").read_text())


def load_si(name: str) -> dict:
    """A shared scenario validated and converted to SI."""
    from app.schema import validate

    return validate(load_raw(name)).to_si()


def _answers(host: str, port: int) -> bool:
    try:
        with socket.create_connection((host, port), timeout=1):
            return True
    except OSError:
        return False


def _need(host: str, port: int, what: str) -> None:
    if _answers(host, port):
        return
    if os.environ.get("CI"):
        pytest.fail(f"{what} on {host}:{port} does not answer (CI must provide it)")
    pytest.skip(f"{what} on {host}:{port} does not answer")


@pytest.fixture(scope="session")
def scenarios_dir() -> Path:
    assert SCENARIOS.is_dir(), f"shared scenarios not found at {SCENARIOS}"
    return SCENARIOS


@contextmanager
def postgres_schema() -> Iterator[str]:
    """A PostgreSQL URL with a fresh schema of its own, dropped afterwards."""
    _need("127.0.0.1", 5432, "PostgreSQL")
    import psycopg

    schema = f"rv_{uuid.uuid4().hex[:12]}"
    plain = PG_BASE_URL
    with psycopg.connect(plain, autocommit=True) as conn:
        conn.execute(f'CREATE SCHEMA "{schema}"')
    sep = "&" if "?" in plain else "?"
    try:
        yield f"{plain}{sep}options=-csearch_path%3D{schema}"
    finally:
        with psycopg.connect(plain, autocommit=True) as conn:
            conn.execute(f'DROP SCHEMA "{schema}" CASCADE')


@contextmanager
def redis_db() -> Iterator[str]:
    """The Redis broker database ``RAILVIB_TEST_REDIS``, flushed before and after use.

    Only tests in the xdist group ``redis`` may use it (see :func:`pytest_collection_modifyitems`).
    """
    _need("127.0.0.1", 6379, "Redis")
    import redis

    r = redis.Redis.from_url(REDIS_URL)
    r.flushdb()
    try:
        yield REDIS_URL
    finally:
        r.flushdb()


@pytest.fixture
def postgres_url() -> Iterator[str]:
    with postgres_schema() as url:
        yield url


@pytest.fixture(scope="module")
def postgres_module_url() -> Iterator[str]:
    """As ``postgres_url``, one schema for a whole test module."""
    with postgres_schema() as url:
        yield url


@pytest.fixture
def redis_url() -> Iterator[str]:
    with redis_db() as url:
        yield url


#: fixtures (of any scope) that touch the one Redis test database
REDIS_FIXTURES = {"redis_url", "redis_postgres_service"}


#: the scheduling weight of a test [s of CPU]: ``slow(cpu_s=...)`` as measured, else these
SLOW_CPU_S, QUICK_CPU_S = 5.0, 0.2


def expected_cpu_s(item) -> float:
    """What a test is expected to cost, for scheduling only (``slow(cpu_s=N)``: measured)."""
    mark = item.get_closest_marker("slow")
    if mark is None:
        return QUICK_CPU_S
    return float(mark.kwargs.get("cpu_s", SLOW_CPU_S))


def _xdist_scope(item) -> str:
    """The work unit of ``item`` as pytest-xdist names it (``xdist.remote``: the sorted
    names of all its ``xdist_group`` marks joined by "_", else the test itself)."""
    names = {
        str(mark.args[0] if mark.args else mark.kwargs.get("name", "default"))
        for mark in item.iter_markers("xdist_group")
    }
    return "_".join(sorted(names)) if names else item.nodeid


@pytest.hookimpl(trylast=True)
def pytest_collection_modifyitems(config, items) -> None:
    """Every test using the Redis database joins the xdist group ``redis`` (one worker).

    Then the order in which ``--dist loadgroup --no-loadscope-reorder`` hands out work
    units (a group, or a test of no group) to the two workers: the costliest first
    (longest processing time first: the last units to start are the short ones, so that
    neither worker idles at the end while the other finishes a long one), except that
    the third and fourth units are the two cheapest: xdist gives each worker a second
    unit at once (it needs a next item before it runs one), and that one waits behind
    the first. Within a unit, pytest's own order (by fixture) is kept."""
    for item in items:
        if REDIS_FIXTURES & set(getattr(item, "fixturenames", ())) or item.get_closest_marker(
            "redis"
        ):
            item.add_marker(pytest.mark.xdist_group("redis"))
    units: dict[str, list] = {}
    for item in items:
        units.setdefault(_xdist_scope(item), []).append(item)
    cost = {scope: sum(map(expected_cpu_s, members)) for scope, members in units.items()}
    order = sorted(units, key=lambda scope: -cost[scope])  # stable: ties keep pytest's order
    if len(order) > 4:
        order[2:2] = [order.pop(), order.pop()]
    items[:] = [item for scope in order for item in units[scope]]


@pytest.fixture(scope="session")
def embedded_service(tmp_path_factory) -> Iterator:
    """One embedded-default ``railvib serve`` (SQLite + filesystem queue) per test process,
    shared by the test modules whose tests each submit their own jobs and read only those
    (service end to end, schedules). Session scope: started once, never again when xdist
    hands a process tests of another module in between. Its beat re-reads the schedules
    every 0.5 s (``tests/test_schedules.py``)."""
    from tests.service import Service

    svc = Service(tmp_path_factory.mktemp("embedded"), {"RAILVIB_BEAT_RELOAD_S": "0.5"})
    svc.start()
    yield svc
    svc.kill()


@pytest.fixture
def sqlite_url(tmp_path: Path) -> str:
    return f"sqlite:///{tmp_path / 'railvib.db'}"


# ---- numba's cache, written once ------------------------------------------------------


def pytest_configure(config) -> None:
    """In the xdist controller: compile the solver's numba kernels into the cache in the
    background (tests/numba_warm.py: the time-domain loop and FFT blocks, the periodic
    track's lattice sums, the NORM contact's steps, the layered ground's stacks, the
    tunnel's ring modes and half-space correction; not the strip sums of the slab on
    ground, the NORM table's nodes)
    while the workers start and collect, instead of every worker and service
    process compiling them at its first run on a fresh checkout. Nothing waits for it to
    end: a process that needs a kernel the warm-up is compiling waits for that compile
    and loads it (``solver.compile_lock``); one that needs a kernel not cached yet
    compiles it, the others that need it meanwhile waiting in turn.
    ``RAILVIB_TEST_NUMBA_WARM=0``: no warm-up (a pytest run inside a test, whose tests
    call no kernel: ``tests/test_suite_isolation.py``)."""
    if getattr(config, "workerinput", None) is not None or not getattr(
        config.option, "numprocesses", None
    ):
        return
    if os.environ.get("RAILVIB_TEST_NUMBA_WARM") == "0":
        return
    import subprocess
    import sys

    config._railvib_numba_warm = subprocess.Popen(
        [sys.executable, "-m", "tests.numba_warm"],
        cwd=ROOT,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )


def pytest_unconfigure(config) -> None:
    """The warm-up is long done after a whole run (~55 s of CPU on a fresh checkout, 0.1 s
    once its stamp says the cache is written); after a short one it is ended, not
    waited for (what it compiled so far stays in the cache; the next run goes on).

    Then the heap is frozen (``gc.freeze``), as ``railvib`` does before it exits
    (:func:`app.cli.program`): the interpreter's finalisation leaves the objects of the
    run to the operating system instead of collecting them, which cost a process that
    had collected the whole suite 1.5-1.8 s of CPU (0.1 s frozen), at the end of the run
    in each xdist worker."""
    proc = getattr(config, "_railvib_numba_warm", None)
    if proc is not None:
        if proc.poll() is None:
            proc.kill()
        proc.wait()
    import gc

    gc.freeze()


# ---- per-test CPU (``--durations-cpu=N``) ----------------------------------------------
# Wall-clock durations on a machine shared with other work say little; this reports the
# CPU seconds each test cost: this process's (time.process_time), its finished child
# processes' (RUSAGE_CHILDREN: CLI runs, stopped services) and its live descendants'
# (/proc: a session service's worker computing a job is counted in the test that waits
# for it, not at the teardown of the service's last user).

_TICK = os.sysconf("SC_CLK_TCK")
#: this process's descendants as last found, and when (at most one search every
#: RESCAN_S; between searches the known ones are read, and a process that ends is
#: counted in its parent's reaped children)
_TREE: dict = {"pids": [], "at": -1e9}
RESCAN_S = 1.0


def _stat(pid: int) -> list[str] | None:
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()
    except (OSError, IndexError):
        return None


def _search_descendants() -> list[int]:
    """This process's descendants: the tree walked down from this process through the
    children files (a read per thread of this process and of its descendants: 1.2-1.4 ms
    with a session service's four processes, load ~10; the same pids), else through
    every process's stat in /proc (9.5-11.4 ms on that host, ~130 processes)."""
    found, stack = [], children_files(os.getpid())
    if stack is not None:
        while stack:
            pid = stack.pop()
            found.append(pid)
            stack.extend(children_files(pid) or ())
        return found
    children: dict[int, list[int]] = {}
    try:
        names = os.listdir("/proc")
    except OSError:
        names = []
    for name in names:
        if name.isdigit() and (fields := _stat(int(name))):
            children.setdefault(int(fields[1]), []).append(int(name))
    stack = list(children.get(os.getpid(), ()))
    while stack:
        pid = stack.pop()
        found.append(pid)
        stack.extend(children.get(pid, ()))
    return found


def _descendants() -> list[int]:
    now = time.monotonic()
    if now - _TREE["at"] >= RESCAN_S:
        _TREE.update(pids=_search_descendants(), at=now)
    return _TREE["pids"]


#: CPU seconds of descendants that ended unreaped within this process's tree (a service
#: killed outright, :meth:`tests.service.Service.kill`: its worker's CPU never reaches
#: this process's RUSAGE_CHILDREN), as last read before they were killed
_LOST_CPU = [0.0]
#: their (pid, start time): no longer read as live descendants (a killed process is
#: still in /proc until it is gone, and the list of descendants is read again only every
#: RESCAN_S, so they would be counted twice: the session service's at the last test's
#: teardown, ~19 s); the start time tells a later process with the same pid apart
_LOST_PIDS: set[tuple[int, str]] = set()


def count_cpu_of_family(root: int) -> None:
    """Add the CPU seconds of the live descendants of ``root`` (each with its reaped
    children) to :data:`_LOST_CPU`, just before they are killed with ``root``, which this
    process reaps (its own CPU reaches RUSAGE_CHILDREN), they not: the per-test CPU then
    goes on without a jump (a negative test) when they vanish."""
    children: dict[int, list[int]] = {}
    for name in os.listdir("/proc"):
        if name.isdigit() and (fields := _stat(int(name))):
            children.setdefault(int(fields[1]), []).append(int(name))
    stack, total = list(children.get(root, ())), 0.0
    while stack:
        pid = stack.pop()
        if (fields := _stat(pid)) is not None:
            total += sum(int(x) for x in fields[11:15]) / _TICK
            _LOST_PIDS.add((pid, fields[19]))
        stack.extend(children.get(pid, ()))
    _LOST_CPU[0] += total


def _descendants_cpu() -> float:
    """CPU seconds of this process's live descendants, each with its reaped children
    (utime + stime + cutime + cstime of /proc/PID/stat; 0 where there is no /proc)."""
    total = 0.0
    for pid in _descendants():
        fields = _stat(pid)
        if fields is not None and (pid, fields[19]) not in _LOST_PIDS:
            total += sum(int(x) for x in fields[11:15]) / _TICK
    return total


def pytest_addoption(parser) -> None:
    parser.addoption(
        "--durations-cpu",
        type=int,
        default=None,
        metavar="N",
        help="show the N tests that used the most CPU (this process, its finished children "
        "and its live descendants); 0 for all",
    )
    parser.addoption(
        "--timeline",
        action="store_true",
        default=False,
        help="show when each test process started, finished collecting, ran its first "
        "test and ended its last (wall seconds from the run's start, and its own CPU)",
    )


def _cpu_now() -> float:
    children = resource.getrusage(resource.RUSAGE_CHILDREN)
    return (time.process_time() + children.ru_utime + children.ru_stime + _descendants_cpu()
            + _LOST_CPU[0])  # fmt: skip


# ---- where a process's time goes outside its tests (``--timeline``) --------------------
# Each process (the xdist controller, each worker) notes the wall time and its own CPU
# (user + sys, no children) at: its start (/proc), collection finished, first test
# started, last test ended; a worker sends its marks to the controller with its
# ``workeroutput`` (xdist), which prints them relative to its own start.


def _process_start() -> float:
    """This process's start [s since the epoch] (/proc; now where there is no /proc)."""
    try:
        with open("/proc/self/stat") as f:
            ticks = int(f.read().rsplit(")", 1)[1].split()[19])
        with open("/proc/stat") as f:
            boot = next(int(line.split()[1]) for line in f if line.startswith("btime"))
    except (OSError, StopIteration, IndexError, ValueError):
        return time.time()
    return boot + ticks / _TICK


_MARKS: dict[str, tuple[float, float]] = {}


def _mark(name: str, *, first: bool = False) -> None:
    if not (first and name in _MARKS):
        _MARKS[name] = (time.time(), time.process_time())


def pytest_collection_finish(session) -> None:
    _mark("collected")


def pytest_sessionfinish(session) -> None:
    workeroutput = getattr(session.config, "workeroutput", None)
    if workeroutput is not None and session.config.getoption("--timeline"):
        workeroutput["railvib_timeline"] = {"start": _process_start(), **_MARKS}


@pytest.hookimpl(optionalhook=True)
def pytest_testnodedown(node, error) -> None:
    """xdist, in the controller: a worker's marks (``--timeline``)."""
    marks = getattr(node, "workeroutput", {}).get("railvib_timeline")
    if marks is not None:
        _WORKER_MARKS[node.gateway.id] = marks


_WORKER_MARKS: dict[str, dict] = {}


def _show_timeline(terminalreporter) -> None:
    rows = dict(sorted(_WORKER_MARKS.items())) or {"main": {"start": _process_start(), **_MARKS}}
    t0 = min(_process_start(), *(m["start"] for m in rows.values()))
    terminalreporter.write_sep("=", "timeline (wall s from the run's start; the process's CPU s)")
    for name, m in rows.items():
        cells = [f"{name}: start {m['start'] - t0:.1f}"]
        for key in ("collected", "first test", "last test end"):
            if key in m:
                wall, cpu = m[key]
                cells.append(f"{key} {wall - t0:.1f} (CPU {cpu:.1f})")
        terminalreporter.write_line(", ".join(cells))
    ends = [m["last test end"][0] for m in rows.values() if "last test end" in m]
    if len(ends) > 1:
        terminalreporter.write_line(f"last tests' ends differ by {max(ends) - min(ends):.1f} s")


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_protocol(item, nextitem):
    _mark("first test", first=True)
    start = _cpu_now()
    item.user_properties.append(("cpu_start", start))
    yield
    _mark("last test end")


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    outcome = yield
    report = outcome.get_result()
    if call.when == "teardown":
        start = dict(item.user_properties).get("cpu_start")
        if start is not None:
            report.user_properties.append(("cpu_s", _cpu_now() - start))


def pytest_terminal_summary(terminalreporter, exitstatus, config) -> None:
    if config.getoption("--timeline") and getattr(config, "workerinput", None) is None:
        _show_timeline(terminalreporter)
    n = config.getoption("--durations-cpu")
    if n is None or getattr(config, "_railvib_cpu_shown", False):
        return
    config._railvib_cpu_shown = True  # once, should the hook be called twice
    rows = []
    for reports in terminalreporter.stats.values():
        for rep in reports:
            if getattr(rep, "when", None) == "teardown":
                cpu = dict(getattr(rep, "user_properties", ())).get("cpu_s")
                if cpu is not None:
                    rows.append((cpu, rep.nodeid))
    rows.sort(reverse=True)
    total = sum(c for c, _ in rows)
    terminalreporter.write_sep("=", f"CPU per test (s; {total:.1f} s in {len(rows)} tests)")
    for cpu, nodeid in rows[: n or None]:
        terminalreporter.write_line(f"{cpu:8.2f}  {nodeid}")
