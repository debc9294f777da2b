"""A real railvib service in subprocesses (API + Celery worker) for end-to-end tests."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from contextlib import contextmanager, suppress
from functools import cache
from pathlib import Path

import httpx

ROOT = Path(__file__).resolve().parents[1]
#: ``sitecustomize`` of the job gate (see :meth:`Service.held`)
GATE_PATH = Path(__file__).resolve().parent / "service_gate"


def light_scenario(seed: int | None = None) -> dict:
    """The job of the service tests: ``ballasted_two_layer_continuous`` (both domains, its
    15 series) with the pads and the ballast damped by viscous dampers (28 and 160 kN s/m:
    ``eta k / w`` at 500 and 100 Hz) instead of loss factors. The tests of the service
    check how a job travels (queue, claim, kill, requeue, store), not its physics (every
    shared scenario as written runs through the service in
    ``test_every_shared_scenario_succeeds_through_the_service``): the time domain's causal
    fit of the hysteretic original iterates without converging (28 % misfit, warned),
    5.7 s of CPU per job, the viscous track fits at once, 0.85 s (measured in one
    process, load 6). ``seed``: a random seed of its own, so that the job is computed,
    not found identical to an earlier one (issue 16)."""
    from tests.conftest import load_raw

    doc = load_raw("ballasted_two_layer_continuous")
    doc["track"]["pad"] = {"stiffness": "350 MN/m", "damping": "28 kN*s/m"}
    doc["track"]["ballast"] = {"stiffness": "100 MN/m", "damping": "160 kN*s/m"}
    if seed is not None:
        doc["excitation"]["random_seed"] = seed
    return doc


@cache
def ssl_context():
    """httpx's default SSL context (certifi's bundle), made once per process: a client
    makes its own otherwise, 28 ms of CPU each (the services are plain HTTP, but httpx
    builds the context whatever the URL), 1 ms with this one."""
    return httpx.create_ssl_context()


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


#: the period of :meth:`Service.start`'s readiness polls [s]
START_POLL_S = 0.1


class Service:
    """``railvib serve`` on a free port with its own data directory and settings."""

    def __init__(
        self, data_dir: Path, env: dict[str, str] | None = None, args: tuple[str, ...] = ()
    ):
        """``args``: more arguments of ``railvib serve`` (``--no-beat`` where a test
        needs no sweep and no schedules: one process and ~1.5 s of CPU less)."""
        self.data_dir = data_dir
        self.args = tuple(args)
        self.port = free_port()
        self.url = f"http://127.0.0.1:{self.port}"
        self.env = os.environ.copy()
        self.env.update(
            {
                "RAILVIB_DATA_DIR": str(data_dir),
                "RAILVIB_SWEEP_INTERVAL_S": "1",
                "RAILVIB_QUEUED_STALE_S": "3",
                "RAILVIB_HEARTBEAT_S": "0.5",
                # the worker's own heartbeat (/health) at its production period, not the
                # jobs' 0.5 s: a write to the database twice a second cost an idle service
                # 0.55 % of a core; no test waits for it (a worker is missing from /health
                # after RAILVIB_RUNNING_STALE_S)
                "RAILVIB_WORKER_HEARTBEAT_S": "5",
                # a first numba compile holds the GIL (and so the heartbeat) for seconds on a
                # loaded machine; dead workers are found by their PID, not by this
                "RAILVIB_RUNNING_STALE_S": "30",
                # a dead worker is restarted 0.1 s after its exit, not 1 s (the restart is
                # under test, not its backoff)
                "RAILVIB_RESTART_BACKOFF_S": "0.1",
                "PYTHONUNBUFFERED": "1",
            }
        )
        #: while this file exists every job of the service waits at its start (held)
        self.gate = data_dir / "gate.closed"
        self.env["RAILVIB_TEST_GATE"] = str(self.gate)
        self.env["PYTHONPATH"] = os.pathsep.join(
            p for p in (str(GATE_PATH), self.env.get("PYTHONPATH")) if p
        )
        self.env.update(env or {})
        self.log = (data_dir / "service.log").open("wb")
        self.proc: subprocess.Popen | None = None

    def spawn(self) -> Service:
        """``railvib serve`` started, not waited for (:meth:`start` waits until healthy)."""
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "app.cli", "serve", "--port", str(self.port), *self.args],
            env=self.env,
            cwd=ROOT,
            stdout=self.log,
            stderr=subprocess.STDOUT,
            start_new_session=True,
        )
        return self

    def start(self, timeout: float = 90.0) -> Service:
        self.spawn()
        assert self.proc is not None
        deadline = time.monotonic() + timeout
        # one client for all the polls: each ``httpx.get`` builds a client and its SSL
        # context (~28 ms of CPU). Polled every START_POLL_S: until uvicorn listens a poll
        # is a refused connection, then a /health the API answers 503 until the worker's
        # first heartbeat (the last to be ready, ~0.3 s after the API)
        with httpx.Client(timeout=2, verify=ssl_context()) as client:
            while time.monotonic() < deadline:
                if self.proc.poll() is not None:
                    raise RuntimeError(f"service exited: {self.read_log()[-3000:]}")
                try:
                    if client.get(f"{self.url}/health").status_code == 200:
                        return self
                except httpx.HTTPError:
                    pass
                time.sleep(START_POLL_S)
        raise RuntimeError(f"service not healthy in {timeout} s: {self.read_log()[-3000:]}")

    def hold(self) -> None:
        """Jobs started from now on wait, ``running``, until :meth:`release`: a job in
        the middle of its computation for the tests that kill, stop or cancel it, without
        the CPU of a long scenario (``tests/service_gate/sitecustomize.py``)."""
        self.gate.touch()

    def release(self) -> None:
        self.gate.unlink(missing_ok=True)

    @contextmanager
    def held(self):
        self.hold()
        try:
            yield
        finally:
            self.release()

    def read_log(self) -> str:
        self.log.flush()
        return Path(self.log.name).read_text(errors="replace")

    def stop(self) -> None:
        if self.proc and self.proc.poll() is None:
            os.killpg(self.proc.pid, signal.SIGTERM)
            try:
                self.proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                os.killpg(self.proc.pid, signal.SIGKILL)
                self.proc.wait()
        self.log.close()

    def kill(self) -> None:
        """End the service at once (SIGKILL of serve's group and of its worker's and
        beat's), for a fixture's teardown: :meth:`stop`'s graceful stop (the worker's warm
        shutdown, whose pool child sleeps 1 s on its way out) took 1.5-2.3 s; it is run
        where it is under test (``tests/test_service_faults.py``). The CPU of the killed
        processes, which no process of the tests reaps, is counted as they end
        (``tests.conftest.count_cpu_of_family``)."""
        if self.proc and self.proc.poll() is None:
            from app.supervise import processes
            from tests.conftest import count_cpu_of_family

            children = processes(parent=self.proc.pid)  # the worker and beat, own groups
            count_cpu_of_family(self.proc.pid)
            os.killpg(self.proc.pid, signal.SIGKILL)
            for pid in children:
                with suppress(ProcessLookupError):
                    os.killpg(pid, signal.SIGKILL)
            self.proc.wait()
        self.log.close()

    def client(self) -> httpx.Client:
        return httpx.Client(base_url=self.url, timeout=30, verify=ssl_context())


#: polls of :func:`wait_for`: the first after FIRST_POLL_S, each next one GROWTH times later,
#: at most MAX_POLL_S apart. A job is seen on average half a pause after its end, and the
#: pause after t s of waiting is about (GROWTH - 1) t: 1.25 and 1 s had the tests of the
#: service's own jobs (2-5 s each) idle ~0.3-0.5 s past each end. A status request costs
#: ~1.0-1.4 ms of the API's CPU and ~0.8 ms of the test's (a light job's status, 200
#: requests, load ~4): a 3 s wait makes 21 polls (13 before, +16 ms of CPU), a 100 s
#: scenario 216 (110, +0.2 s of CPU of its ~30 s).
FIRST_POLL_S, GROWTH, MAX_POLL_S = 0.05, 1.1, 0.5


def wait_for(client: httpx.Client, job_id: str, timeout: float = 240.0, until=None) -> dict:
    """Poll a job until ``until(job)`` (default: a terminal status)."""
    until = until or (lambda j: j["status"] in ("succeeded", "failed", "cancelled"))
    deadline = time.monotonic() + timeout
    pause = FIRST_POLL_S
    while time.monotonic() < deadline:
        job = client.get(f"/v1/jobs/{job_id}").json()
        if until(job):
            return job
        time.sleep(pause)
        pause = min(pause * GROWTH, MAX_POLL_S)
    raise TimeoutError(f"job {job_id} still {job['status']} after {timeout} s")
