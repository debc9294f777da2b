"""``railvib serve`` under faults (issue 13): a dead worker is restarted (item 7), and
SIGTERM drains: the running job finishes within the bound, or is handed back to the
queue at once and runs right after the restart (item 11).

The running jobs are held at the start of their computation by the test gate
(``Service.hold``, ``tests/service_gate``) while the service is stopped, then released:
a job is certainly running when the signal comes, whatever the machine's speed, and no
test computes a long scenario to keep it busy."""

from __future__ import annotations

import os
import signal
import time
import uuid

import pytest

from tests.conftest import count_cpu_of_family
from tests.service import Service, light_scenario, wait_for

#: what the worker writes when serve stops it (Celery's warm shutdown)
DRAINING = "Warm shutdown"
#: the drain bound of the services whose running job must finish during the stop [s]
LONG_DRAIN_S = "120"


def _doc(seed: int | None = None) -> dict:
    """A short scenario (its running time comes from the gate, not from the solver);
    ``seed``: a random seed of its own (an identical scenario is computed once, issue 16)."""
    doc = light_scenario(seed)
    doc["analysis"]["time_domain"] = {"enabled": False}
    return doc


# the SIGTERM tests start (and stop) services of their own; the dead worker is the
# session's embedded service's
pytestmark = [pytest.mark.service, pytest.mark.slow]


def _children(pid: int) -> list[int]:
    from app.supervise import processes

    return processes(parent=pid)


def _wait(predicate, timeout: float, what: str):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        time.sleep(0.2)
    raise TimeoutError(what)


def _workers(pid: int) -> list[int]:
    """The children of ``pid`` that run ``railvib worker`` (serve also runs ``beat``)."""
    out = []
    for child in _children(pid):
        try:
            argv = open(f"/proc/{child}/cmdline", "rb").read().split(b"\0")
        except OSError:
            continue
        if b"worker" in argv:
            out.append(child)
    return out


def test_a_dead_worker_is_restarted_and_jobs_still_run(embedded_service):
    """On the session's service (its other tests wait for their jobs, so none is lost
    here): the worker is killed with its pool and the service runs jobs again."""
    svc = embedded_service
    (worker,) = _workers(svc.proc.pid)
    # its pool children, orphaned by the kill, never reach a reaper of this process's
    # tree: their CPU (the session's jobs so far) is counted now (--durations-cpu)
    count_cpu_of_family(worker)
    os.killpg(worker, signal.SIGKILL)  # the worker and its pool, as on a crash
    new = _wait(lambda: [p for p in _workers(svc.proc.pid) if p != worker], 30,
                "no new worker")  # fmt: skip
    assert new
    with svc.client() as c:
        _wait(lambda: c.get("/health").status_code == 200, 60, "not healthy again")
        doc = _doc()
        doc["excitation"]["random_seed"] = new[0]  # not a result computed before (reuse)
        job = wait_for(c, c.post("/v1/jobs", json=doc).json()["id"], timeout=120)
        assert job["status"] == "succeeded", job
    assert "worker exited unexpectedly" in svc.read_log()


@pytest.fixture(scope="module")
def handed_on():
    """The running service one SIGTERM test leaves to the next (at most one), so that
    the next need not start its own; stopped at the end if none took it."""
    services: list[Service] = []
    yield services
    for svc in services:
        svc.kill()


# one process runs both (xdist): the restart of the first is the service the second stops
@pytest.mark.xdist_group("sigterm")
def test_sigterm_requeues_the_running_job_at_once(tmp_path, handed_on):
    """With a drain bound shorter than the job, serve stops at the bound and the job is
    back in the queue: the next start runs it at once (it waited ~68 s before). Without
    a beat, so no sweep: only the requeue's own send can start the job again.

    The restart's own drain bound plays no part here: it is the long one, and the
    restarted service, still running, is handed on to
    :func:`test_sigterm_lets_the_running_job_finish` (one start of serve, its worker
    and the worker's first job less: ~3.5 s of CPU)."""
    env = {"RAILVIB_DRAIN_TIMEOUT_S": "0.2", "RAILVIB_RUNNING_STALE_S": "120"}
    svc = Service(tmp_path, env, args=("--no-beat",)).start()
    svc.hold()  # the job stays running through the stop; released after the restart
    with svc.client() as c:
        job_id = c.post("/v1/jobs", json=_doc()).json()["id"]
        wait_for(c, job_id, until=lambda j: j["status"] == "running")
    os.kill(svc.proc.pid, signal.SIGTERM)
    svc.proc.wait(timeout=60)
    assert "requeued 1 job(s)" in svc.read_log()
    svc.stop()
    again = Service(tmp_path, env | {"RAILVIB_DRAIN_TIMEOUT_S": LONG_DRAIN_S}, args=("--no-beat",))
    again.log = (tmp_path / "service2.log").open("wb")
    again.start()
    try:
        with again.client() as c:
            t0 = time.monotonic()
            job = wait_for(c, job_id, until=lambda j: j["status"] != "queued", timeout=60)
            assert time.monotonic() - t0 < 20, "the requeued job waited for the sweep"
            again.release()
            job = wait_for(c, job_id, timeout=240)
            assert job["status"] == "succeeded" and job["attempts"] == 1, job
    except BaseException:
        again.release()
        again.stop()
        raise
    handed_on.append(again)


@pytest.mark.xdist_group("sigterm")
def test_sigterm_lets_the_running_job_finish(tmp_path, handed_on):
    """The job is held until serve has the signal and stops its worker: it runs, and is
    stored, during the drain (no beat: the sweep plays no part). On the service the
    requeue test restarted, where that test ran first in this process (a service with
    the same settings and no job running); else on one of its own."""
    svc = handed_on.pop() if handed_on else None
    if svc is not None and svc.proc.poll() is not None:
        svc.stop()  # it died after its test: start one here
        svc = None
    if svc is None:
        env = {"RAILVIB_DRAIN_TIMEOUT_S": LONG_DRAIN_S}
        svc = Service(tmp_path, env, args=("--no-beat",)).start()
    assert svc.env["RAILVIB_DRAIN_TIMEOUT_S"] == LONG_DRAIN_S and "--no-beat" in svc.args
    svc.hold()
    with svc.client() as c:
        # not the requeue test's scenario, which would be found computed (issue 16)
        job_id = c.post("/v1/jobs", json=_doc(seed=uuid.uuid4().int % 2**31)).json()["id"]
        wait_for(c, job_id, until=lambda j: j["status"] == "running")
    seen = len(svc.read_log())  # a log of the service's earlier life is not this stop's
    os.kill(svc.proc.pid, signal.SIGTERM)
    _wait(lambda: DRAINING in svc.read_log()[seen:], 60, "serve did not stop its worker")
    assert svc.proc.poll() is None  # still draining
    svc.release()
    svc.proc.wait(timeout=180)
    svc.stop()
    from app.db import session_scope
    from app.storage import get_job

    url = f"sqlite:///{(svc.data_dir / 'railvib.db').resolve()}"
    with session_scope(url) as db:
        assert get_job(db=db, job_id=job_id).status == "succeeded"
