"""Job execution without Celery (worker.execution): claims, attempts, duplicates, failures,
database faults around the result and the cancel/result race (issue 13, items 1, 2, 6).

These run the real solver on the embedded SQLite database and on the real PostgreSQL.
"""

from __future__ import annotations

import socket
import subprocess
import threading
from datetime import timedelta

import pytest
from fastapi.testclient import TestClient
from sqlalchemy.exc import OperationalError

import worker.execution as execution
from app.api import create_app
from app.config import Settings
from app.db import migrate, session_scope, utcnow
from app.storage import (
    JobNotFound,
    cancel_job,
    create_job,
    get_job,
    record_result,
    series_names,
)
from tests.conftest import load_si
from tests.faults import MemoryQueue
from worker.execution import claim_token, execute, worker_id

FAST = "ballasted_two_layer_continuous"


@pytest.fixture(scope="module", params=["sqlite", "postgres"])
def settings(request, tmp_path_factory):
    if request.param == "sqlite":
        url = f"sqlite:///{tmp_path_factory.mktemp('exec') / 'railvib.db'}"
    else:
        url = request.getfixturevalue("postgres_module_url")
    s = Settings(database_url=url, running_stale_s=4.0, heartbeat_s=0.5)
    migrate(s.sqlalchemy_url)
    return s


@pytest.fixture(autouse=True)
def _quick_backoff(monkeypatch):
    monkeypatch.setattr(execution, "BACKOFF", (0.01, 0.02, 0.05))


def _session(settings):
    return session_scope(settings.sqlalchemy_url, settings.db_options)


def _job(settings, **fields) -> str:
    """A queued job (or with ``fields``) of FAST, frequency domain only, every 10 Hz as
    tests/test_batches.py's ``small()``: what is checked here is the job's life (claims,
    attempts, the result stored or not), which no grid changes; a solver run of it costs
    0.03 s of CPU instead of the shared scenario's 0.19 s (2 Hz, 10-3000 Hz)."""
    si = load_si(FAST)
    si["analysis"]["time_domain"] = {"enabled": False}
    si["analysis"]["frequency"]["step"] = 10.0
    with _session(settings) as db:
        job = create_job(db=db, scenario_si=si)
        for k, v in fields.items():
            setattr(job, k, v)
        return job.id


def _row(settings, job_id):
    with _session(settings) as db:
        job = get_job(db=db, job_id=job_id)
        return job, series_names(db=db, job_id=job_id)


def _dead_pid() -> int:
    """The PID of a process of this host that has ended (``true``: no interpreter start)."""
    p = subprocess.Popen(["true"])
    p.wait()
    return p.pid


@pytest.fixture(scope="module")
def live_pid():
    """Another live process of this host (a claim by it looks like a busy worker)."""
    p = subprocess.Popen(["sleep", "600"])
    yield p.pid
    p.kill()
    p.wait()


HOST = socket.gethostname()


def test_execute_succeeds_and_a_second_delivery_does_nothing(settings):
    job_id = _job(settings)
    assert execute(job_id, settings) == "succeeded"
    job, names = _row(settings, job_id)
    assert job.attempts == 1 and job.claim_token == claim_token()
    assert execute(job_id, settings) == "skipped"
    job, again = _row(settings, job_id)
    assert again == names and job.attempts == 1


def test_a_job_held_by_a_live_worker_is_left_alone(settings, live_pid):
    job_id = _job(settings, status="running", attempts=1, claimed_by=f"{HOST}:{live_pid}",
                  claim_token="other", heartbeat_at=utcnow())  # fmt: skip
    assert execute(job_id, settings) == "skipped"


def test_a_job_whose_worker_died_is_taken_over(settings):
    job_id = _job(settings, status="running", attempts=1, claimed_by=f"{HOST}:{_dead_pid()}",
                  claim_token="other", heartbeat_at=utcnow())  # fmt: skip
    assert execute(job_id, settings) == "succeeded"
    assert _row(settings, job_id)[0].attempts == 2


def test_a_stale_heartbeat_beats_a_live_pid(settings, live_pid):
    """Item 1a: a live process with the recorded PID kept the job ``running`` forever."""
    old = utcnow() - timedelta(seconds=10 * settings.running_stale_s)
    job_id = _job(settings, status="running", attempts=1, claimed_by=f"{HOST}:{live_pid}",
                  claim_token="other", heartbeat_at=old, started_at=old)  # fmt: skip
    assert execute(job_id, settings) == "succeeded"
    assert _row(settings, job_id)[0].attempts == 2


def test_a_claim_of_this_pid_by_an_earlier_process_is_taken_over(settings):
    """Item 1b: after a container restart a new process has the old PID: the claim
    token tells the earlier process from this one, even with a fresh heartbeat."""
    job_id = _job(settings, status="running", attempts=1, claimed_by=worker_id(),
                  claim_token="token-of-the-process-before-the-restart",
                  heartbeat_at=utcnow())  # fmt: skip
    assert execute(job_id, settings) == "succeeded"
    assert _row(settings, job_id)[0].attempts == 2


def test_attempts_are_bounded(settings):
    job_id = _job(settings, status="queued", attempts=2)
    assert execute(job_id, settings.model_copy(update={"max_attempts": 2})) == "skipped"
    job, _ = _row(settings, job_id)
    assert job.status == "failed" and "gave up after 2 attempts" in job.error


def test_an_unsupported_model_fails_with_the_reason(settings):
    si = load_si(FAST)  # ground receivers beside a ballasted track: not in version 1
    si["ground"] = load_si("tram_slab_soft_ground")["ground"]
    si["receivers"] = [{"name": "r", "x": 0.0, "y": 10.0, "quantity": "velocity"}]
    with _session(settings) as db:
        job_id = create_job(db=db, scenario_si=si).id
    assert execute(job_id, settings) == "failed"
    job, _ = _row(settings, job_id)
    assert job.status == "failed" and job.error and "internal error" not in job.error


def test_a_cancelled_job_is_not_run(settings):
    job_id = _job(settings, status="cancelled")
    assert execute(job_id, settings) == "skipped"


def test_a_cancel_between_the_claims_read_and_write_wins(tmp_path, monkeypatch):
    """A job cancelled while queued was set back to ``running`` on SQLite (seen in the
    service test of a queued cancel): SQLite ignores ``FOR UPDATE``, so the claim read
    ``queued``, the cancel committed, and the claim wrote ``running`` over it. The claim
    is a compare-and-set on what it read, so the cancel stands and nothing runs.
    (PostgreSQL's row lock makes the cancel wait for the claim instead.)"""
    s = Settings(
        database_url=f"sqlite:///{tmp_path / 'race.db'}", running_stale_s=4.0, heartbeat_s=0.5
    )
    migrate(s.sqlalchemy_url)
    job_id = _job(s)
    real = execution.get_job

    def read_then_cancel(**kwargs):
        job = real(**kwargs)
        with _session(s) as other:
            assert cancel_job(db=other, job_id=job_id)
        return job

    monkeypatch.setattr(execution, "get_job", read_then_cancel)
    assert execution._claim(job_id, s, worker_id(), claim_token()) is None
    job, names = _row(s, job_id)
    assert job.status == "cancelled" and job.attempts == 0 and names == []


def _flaky(real, failures: int):
    calls = {"n": 0}

    def wrapper(**kwargs):
        calls["n"] += 1
        if calls["n"] <= failures:
            raise OperationalError("INSERT ...", {}, Exception("server closed the connection"))
        return real(**kwargs)

    return wrapper, calls


def test_a_database_error_writing_the_result_is_retried(settings, monkeypatch):
    """Item 1a: a database error around the result write ended the task with the row
    ``running``; it is retried, and the job succeeds once."""
    wrapper, calls = _flaky(execution.record_result, failures=2)
    monkeypatch.setattr(execution, "record_result", wrapper)
    job_id = _job(settings)
    assert execute(job_id, settings) == "succeeded"
    job, names = _row(settings, job_id)
    assert calls["n"] == 3 and job.status == "succeeded" and job.attempts == 1 and names


def test_a_lasting_database_error_fails_the_job_with_the_reason(settings, monkeypatch):
    wrapper, _ = _flaky(execution.record_result, failures=10**6)
    monkeypatch.setattr(execution, "record_result", wrapper)
    job_id = _job(settings)
    assert execute(job_id, settings) == "failed"
    job, names = _row(settings, job_id)
    assert job.status == "failed" and "could not store the result" in job.error
    assert names == []


def test_a_failed_read_leaves_the_job_to_a_redelivery(settings, monkeypatch):
    """Item 1a: the read before the solver fails for good: the task ends with the row
    ``running``; a redelivery (same live process, as in the report) takes it over."""
    real = execution.read_scenario
    monkeypatch.setattr(execution, "read_scenario", lambda *a: (_ for _ in ()).throw(
        OperationalError("SELECT", {}, Exception("connection lost"))))  # fmt: skip
    job_id = _job(settings)
    with pytest.raises(OperationalError):
        execute(job_id, settings)
    assert _row(settings, job_id)[0].status == "running"
    monkeypatch.setattr(execution, "read_scenario", real)
    assert execute(job_id, settings) == "succeeded"
    assert _row(settings, job_id)[0].attempts == 2


def test_a_time_limit_is_reported_as_such(settings, monkeypatch):
    """Item 6: it was ``internal error: SoftTimeLimitExceeded``."""
    from celery.exceptions import SoftTimeLimitExceeded

    import solver.chain

    def slow(*_a, **_k):
        raise SoftTimeLimitExceeded()

    monkeypatch.setattr(solver.chain, "run", slow)
    job_id = _job(settings)
    assert execute(job_id, settings) == "failed"
    error = _row(settings, job_id)[0].error
    assert error.startswith("time limit exceeded") and "internal" not in error


def test_a_cancel_racing_the_result_write_never_keeps_both(settings):
    """Item 2: 6 of 20 racing cancels ended ``cancelled`` with the full result stored.
    Now each race has one winner: cancelled without series, or succeeded with them
    (and the cancel answered 409)."""
    import numpy as np

    app = create_app(settings, sweep=False, queue=MemoryQueue())
    token = claim_token()
    series = [({"name": f"s{i}"}, np.arange(2000.0), [np.arange(2000.0)]) for i in range(5)]
    outcomes = []
    with TestClient(app) as client:
        for _ in range(20):
            job_id = _job(settings, status="running", attempts=1, claim_token=token,
                          claimed_by=worker_id(), heartbeat_at=utcnow())  # fmt: skip
            barrier = threading.Barrier(2)
            answer = {}

            def write(job_id=job_id, barrier=barrier):
                barrier.wait()
                with _session(settings) as db:
                    record_result(db=db, job_id=job_id, attempt=1, claim_token=token,
                                  summary={"x": 1}, series=series, solver_version="t",
                                  solver_seconds=0.0)  # fmt: skip

            def cancel(job_id=job_id, barrier=barrier, answer=answer):
                barrier.wait()
                answer["status"] = client.delete(f"/v1/jobs/{job_id}").status_code

            threads = [threading.Thread(target=write), threading.Thread(target=cancel)]
            for t in threads:
                t.start()
            for t in threads:
                t.join()
            if answer["status"] == 204:  # the write won before the DELETE read the row:
                with pytest.raises(JobNotFound):  # a finished job is deleted, series too
                    _row(settings, job_id)
                outcomes.append("deleted")
                continue
            job, names = _row(settings, job_id)
            if job.status == "cancelled":
                assert names == [] and job.summary is None and answer["status"] == 200
            else:
                assert job.status == "succeeded" and len(names) == 5
                assert answer["status"] == 409
            outcomes.append(job.status)
    assert set(outcomes) <= {"cancelled", "succeeded", "deleted"}
