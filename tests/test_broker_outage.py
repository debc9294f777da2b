"""A frozen broker under concurrent load (issue 13, load run with Redis stopped for 30 s):
the database gate must not trip, no request may fail, every accepted job reaches the queue.

The earlier run got 63 503s: submits blocked on the broker publish held the API's
threads; requests that had checked a database connection out in their tenant
dependency then waited for a thread with the connection held, the pool ran dry, a pool
checkout timed out and the database gate (``app.dbguard``) took it for a database
outage and answered 503 to every request for a while.

Here the API runs in uvicorn with the real Redis (``RAILVIB_TEST_REDIS``) behind a proxy
that stops forwarding (a frozen broker, as a paused redis or a network that drops
packets looks from the client), and the real PostgreSQL. The numbers are the
production ones scaled down: fewer worker threads than clients (8 for 12 clients, as
40 threads for 50 clients) and fewer connections than threads (6 for 8, as 30 for 40).
The test acts as the only consumer: it pops the messages off the Redis queue.
"""

from __future__ import annotations

import asyncio
import base64
import itertools
import json
import threading
import time
from collections import Counter
from typing import TYPE_CHECKING

import httpx
import pytest

from app.api import create_app
from app.config import Settings, TenantLimits
from app.db import migrate
from app.publisher import Publisher
from tests.conftest import load_raw
from tests.faults import FreezableProxy, MemoryQueue
from tests.service import free_port

if TYPE_CHECKING:  # imported by the one test that reads the queue (the xdist group redis)
    import redis

CLIENTS, THREADS, CONNECTIONS = 16, 8, 4
#: the load before the freeze and after the thaw, and the freeze [s]. A publish in the
#: request with a database connection held (the defect) blocks ~2 broker timeouts (2 s)
#: before the queue skips publishing: a freeze past that and the pool timeout (2 s)
#: fails requests (4 s: 9 503s with that defect put back, as the 8 s it froze before)
WARM_S, FROZEN_S = 0.5, 4.0


class InThreadServer:
    """uvicorn serving ``app`` in a thread, with ``threads`` worker threads for the sync
    routes and dependencies (anyio's default is 40)."""

    def __init__(self, app, threads: int):
        import uvicorn

        self.port = free_port()
        config = uvicorn.Config(app, host="127.0.0.1", port=self.port, log_level="warning")
        self.server = uvicorn.Server(config)
        self.threads = threads
        self.thread = threading.Thread(target=lambda: asyncio.run(self._serve()), daemon=True)

    async def _serve(self) -> None:
        import anyio.to_thread

        anyio.to_thread.current_default_thread_limiter().total_tokens = self.threads
        await self.server.serve()

    def __enter__(self) -> str:
        self.thread.start()
        deadline = time.monotonic() + 30
        while not self.server.started:
            assert time.monotonic() < deadline, "uvicorn did not start"
            time.sleep(0.05)
        return f"http://127.0.0.1:{self.port}"

    def __exit__(self, *_exc) -> None:
        self.server.should_exit = True
        self.thread.join(15)


def queued_job_ids(r: redis.Redis) -> list[str]:
    """Pop every message off the ``railvib`` list; the job ids they carry."""
    out = []
    while (raw := r.rpop("railvib")) is not None:
        message = json.loads(raw)
        args, _kwargs, _embed = json.loads(base64.b64decode(message["body"]))
        out.append(args[0])
    return out


def small_scenario() -> dict:
    doc = load_raw("ballasted_two_layer_continuous")
    doc["analysis"]["frequency"] = {"min": "10 Hz", "max": "100 Hz", "step": "10 Hz"}
    doc["analysis"]["time_domain"] = {"enabled": False}
    return doc


@pytest.mark.redis
@pytest.mark.postgres
@pytest.mark.slow
def test_a_frozen_broker_fails_no_request_and_every_job_is_queued(postgres_url, redis_url):
    proxy = FreezableProxy(("127.0.0.1", 6379))
    db_index = redis_url.rsplit("/", 1)[-1]
    settings = Settings(
        database_url=postgres_url,
        broker_url=f"redis://127.0.0.1:{proxy.port}/{db_index}",
        broker_timeout_s=1.0,
        # after a failed publish the queue skips publishing for 1 s, not the default 5:
        # the jobs left to the sweep reach the queue ~1 s after the thaw instead of ~5 s
        # (the skip is not under test; that every job gets there is)
        broker_retry_s=1.0,
        db_pool_size=CONNECTIONS,
        db_max_overflow=0,
        # 2 s, not the default 1 s: on a loaded CI machine a few checkouts of a busy pool
        # took over 0.5 s (4 of 850 requests) with nothing held by the broker; before the
        # fix connections were held for the whole freeze (FROZEN_S), which 2 s still catches
        db_pool_timeout_s=2.0,
        # the broker is under test, not PostgreSQL: a statement starved for 1.5 s (the
        # default bound) at load ~8 failed one request with nothing held by the broker
        db_timeout_s=5.0,
        queued_stale_s=1.0,
        sweep_interval_s=0.5,
        limits=TenantLimits(rate_per_s=10_000, rate_burst=10_000),
    )
    import redis

    migrate(postgres_url)
    consumer = redis.Redis.from_url(redis_url)
    statuses: Counter[str] = Counter()
    accepted: list[str] = []
    stop = threading.Event()
    doc = small_scenario()
    serial = itertools.count()

    def client(base: str) -> None:
        with httpx.Client(base_url=base, timeout=60) as c:
            while not stop.is_set():
                # a scenario of its own each time (an identical one would reuse a job)
                speed = f"{50 + next(serial) / 1000:.3f} km/h"
                r = c.post("/v1/jobs", json=doc | {"speed": speed})
                statuses[f"submit {r.status_code}"] += 1
                if r.status_code != 202:
                    continue
                accepted.append(r.json()["id"])
                for _ in range(3):
                    time.sleep(0.05)
                    s = c.get(f"/v1/jobs/{r.json()['id']}")
                    statuses[f"status {s.status_code}"] += 1

    app = create_app(settings)
    try:
        with InThreadServer(app, THREADS) as base:
            httpx.get(f"{base}/v1/jobs", timeout=30).raise_for_status()
            workers = [
                threading.Thread(target=client, args=(base,), daemon=True) for _ in range(CLIENTS)
            ]
            for w in workers:
                w.start()
            time.sleep(WARM_S)
            proxy.freeze()
            time.sleep(FROZEN_S)
            proxy.thaw()
            time.sleep(WARM_S)
            # on a loaded machine (load ~6) the 16 clients had had only 10 submits answered
            # by now: the clients go on until at least one per client has been accepted
            # (the count is checked below), not for a fixed time
            enough = time.monotonic() + 60
            while statuses["submit 202"] < CLIENTS and time.monotonic() < enough:
                time.sleep(0.05)
            stop.set()
            for w in workers:
                w.join(60)
            bad = {k: v for k, v in statuses.items() if not k.endswith(("202", "200"))}
            assert not bad, f"requests failed while the broker was frozen: {dict(statuses)}"
            assert statuses["submit 202"] >= CLIENTS, dict(statuses)
            # the sweep re-sends what the frozen broker did not take
            seen: set[str] = set()
            deadline = time.monotonic() + 30
            while not set(accepted) <= seen:
                assert time.monotonic() < deadline, (
                    f"{len(set(accepted) - seen)} of {len(accepted)} accepted jobs never "
                    "reached the queue"
                )
                seen.update(queued_job_ids(consumer))
                time.sleep(0.2)
    finally:
        proxy.close()


class BlockedQueue(MemoryQueue):
    """A broker whose publish blocks until released (a frozen Redis)."""

    def __init__(self) -> None:
        super().__init__()
        self.release = threading.Event()

    def send(self, job_id: str) -> bool:
        self.release.wait(10)
        return super().send(job_id)


def test_offering_to_a_blocked_broker_returns_at_once_and_sends_once_it_answers():
    queue = BlockedQueue()
    publisher = Publisher(queue)
    t0 = time.monotonic()
    publisher.offer(["a", "b"])
    publisher.offer(["c"])
    assert time.monotonic() - t0 < 0.5 and queue.sent == []
    assert publisher.pending() == 3 and not publisher.flush(0.2)
    queue.release.set()
    assert publisher.flush(10) and queue.sent == ["a", "b", "c"]
    publisher.close(1)


def test_a_full_backlog_drops_the_newest_and_close_leaves_the_rest_to_the_sweep(caplog):
    queue = BlockedQueue()
    publisher = Publisher(queue, capacity=2)
    publisher.offer(["a", "b", "c", "d"])  # "a" may already be in the thread's hands
    assert publisher.dropped >= 1 and publisher.pending() <= 3
    publisher.close(0.1)
    assert "the sweep will send them" in caplog.text
    queue.release.set()


def test_a_pool_checkout_timeout_does_not_trip_the_database_gate():
    """A pool timeout is this process's congestion, not a database outage: one 503."""
    from sqlalchemy import exc as sa_exc

    from app.dbguard import is_unavailable, trips_gate

    pool_timeout = sa_exc.TimeoutError("QueuePool limit of size 4 overflow 0 reached")
    assert is_unavailable(pool_timeout) and not trips_gate(pool_timeout)
    dead = sa_exc.OperationalError("SELECT 1", {}, Exception("gone"), connection_invalidated=True)
    assert trips_gate(dead)


@pytest.mark.postgres
def test_a_pool_timeout_answers_503_busy_and_the_next_request_succeeds(postgres_url):
    """The pool of one connection is held by this test; the request waits its
    ``db_pool_timeout_s`` and gets a 503 of its own; the gate stays closed."""
    from fastapi.testclient import TestClient

    from app.db import engine_for

    settings = Settings(database_url=postgres_url, db_pool_size=1, db_max_overflow=0,
                        db_pool_timeout_s=0.3)  # fmt: skip
    migrate(settings.sqlalchemy_url)
    app = create_app(settings, sweep=False, queue=MemoryQueue())
    engine = engine_for(settings.sqlalchemy_url, settings.db_options)
    with TestClient(app) as client:
        assert client.get("/v1/jobs").status_code == 200
        held = engine.connect()
        try:
            r = client.get("/v1/jobs")
            assert r.status_code == 503 and r.json()["title"] == "Service busy", r.text
            assert r.headers["retry-after"] == "1"
        finally:
            held.close()
        assert client.get("/v1/jobs").status_code == 200  # not held back by a gate


class ContextQueue(MemoryQueue):
    """Records the logging context's job id at each publish."""

    def __init__(self) -> None:
        super().__init__()
        self.context: list[str | None] = []

    def send(self, job_id: str) -> bool:
        from app.observability import JOB_ID

        self.context.append(JOB_ID.get())
        return super().send(job_id)


def test_publishes_and_sweep_resends_log_with_the_jobs_id(tmp_path):
    """The JSON log lines about a job carry its id (a sweep re-send had none: the browser
    e2e log test failed when the loaded machine made the sweep re-send a job)."""
    from datetime import timedelta

    from app.db import session_scope, utcnow
    from app.storage import create_job
    from app.sweep import sweep_once
    from tests.conftest import load_si

    queue = ContextQueue()
    publisher = Publisher(queue)
    publisher.offer(["a", "b"])
    assert publisher.flush(10) and queue.context == ["a", "b"]
    publisher.close(1)
    settings = Settings(database_url=f"sqlite:///{tmp_path / 'db.sqlite'}")
    migrate(settings.sqlalchemy_url)
    with session_scope(settings.sqlalchemy_url) as db:
        lost = create_job(db=db, scenario_si=load_si("ballasted_two_layer_continuous"))
        lost.enqueued_at = utcnow() - timedelta(hours=1)
        lost_id = lost.id
    queue.context.clear()
    assert sweep_once(settings, queue) == [lost_id] and queue.context == [lost_id]
