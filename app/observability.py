"""Observability: Prometheus metrics at ``/metrics`` and structured JSON logs.

Metrics (prometheus-client, one registry per app):

- ``railvib_http_request_duration_seconds{method, route, status}``: request latency
  (histogram), by route template (``/v1/jobs/{job_id}``), so ids do not become labels;
- ``railvib_jobs{status}``: jobs in the database by status (read at scrape time);
- ``railvib_queue_depth``: messages waiting in the broker queue; ``railvib_broker_up``;
- ``railvib_solver_seconds{vehicle_model, track_model}``: a summary (``_count``,
  ``_sum``) of the solver time of succeeded jobs. The worker records ``solver_seconds``
  on the job row; the API adds up the rows finished since its last scrape, so the figure
  is right whichever process or host ran the job (it restarts from the whole table when
  the API restarts, as a Prometheus counter may).

Logs: :func:`configure_logging` gives the root logger one handler writing one JSON
object per line (python-json-logger) with ``time``, ``level``, ``logger``, ``message``
and ``job_id``: the id of the job the line is about, from a context variable set by the
API for requests on ``/v1/jobs/{id}...`` (and the job a ``POST /v1/jobs`` created, and
the page's ``/?job=<id>``), by the worker around each task (:func:`celery_hooks`) and,
for Celery's ``Task ... received`` line, from the task's argument; ``null`` on lines
about no job.
"""

from __future__ import annotations

import contextvars
import logging
import os
import re
import sys
import time
from datetime import datetime
from typing import TYPE_CHECKING, Any

from sqlalchemy import func, select

from app.config import Settings
from app.db import STATUSES, Job, session_scope
from app.queue import JobQueue

if TYPE_CHECKING:  # the worker and beat import this module for its logging: not FastAPI,
    # nor prometheus-client (~0.1 s of CPU at each start), imported where metrics are made
    from fastapi import FastAPI
    from prometheus_client import CollectorRegistry, Histogram
    from starlette.types import ASGIApp, Message, Receive, Scope, Send

log = logging.getLogger(__name__)

JOB_ID: contextvars.ContextVar[str | None] = contextvars.ContextVar("railvib_job_id", default=None)
_JOB_PATH = re.compile(r"/v1/jobs/([0-9a-fA-F-]{8,64})(?:/|$)")
_JOB_QUERY = re.compile(rb"(?:^|&)job=([0-9a-fA-F-]{8,64})(?:&|$)")
_UUID = re.compile(r"[0-9a-fA-F]{8}-[0-9a-fA-F]{4}-[0-9a-fA-F]{4}-[0-9a-fA-F]{4}-[0-9a-fA-F]{12}")

LATENCY_BUCKETS = (0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1.0, 2.5, 5.0, 10.0)


class JobIdFilter(logging.Filter):
    """Give every record a ``job_id`` (the context's, unless the call passed one)."""

    def filter(self, record: logging.LogRecord) -> bool:
        if getattr(record, "job_id", None) is None:
            record.job_id = JOB_ID.get() or _task_job_id(record)
        return True


def _task_job_id(record: logging.LogRecord) -> str | None:
    """The job of a Celery task record logged outside the task (``Task ... received``):
    the task's first argument, which Celery passes in the record's ``data``."""
    data = getattr(record, "data", None)
    if not isinstance(data, dict) or data.get("name") != "railvib.run_job":
        return None
    match = _UUID.search(str(data.get("args", "")))
    return match.group(0) if match else None


def configure_logging(fmt: str | None = None, level: str | None = None) -> None:
    """Root logging: JSON lines (``RAILVIB_LOG_FORMAT=json``, the default) or text."""
    from pythonjsonlogger.json import JsonFormatter

    fmt = (fmt or os.environ.get("RAILVIB_LOG_FORMAT", "json")).lower()
    level = level or os.environ.get("RAILVIB_LOG_LEVEL", "INFO")
    handler = logging.StreamHandler(sys.stderr)
    handler.addFilter(JobIdFilter())
    if fmt == "json":
        handler.setFormatter(
            JsonFormatter(
                "%(asctime)s %(levelname)s %(name)s %(message)s %(job_id)s %(process)d",
                rename_fields={"asctime": "time", "levelname": "level", "name": "logger"},
                datefmt="%Y-%m-%dT%H:%M:%S%z",
            )
        )
    else:
        handler.setFormatter(
            logging.Formatter("%(asctime)s %(levelname)s %(name)s [job %(job_id)s] %(message)s")
        )
    root = logging.getLogger()
    root.handlers = [handler]
    root.setLevel(level)
    for name in ("uvicorn", "uvicorn.access", "uvicorn.error", "celery"):
        logging.getLogger(name).handlers = []
        logging.getLogger(name).propagate = True


def celery_hooks() -> None:
    """Worker side: JSON logging instead of Celery's, and the job id around each task."""
    from celery import signals

    @signals.setup_logging.connect(weak=False)
    def _setup(**_kwargs: Any) -> None:
        configure_logging()

    tokens: dict[str, contextvars.Token] = {}

    @signals.task_prerun.connect(weak=False)
    def _prerun(task_id: str | None = None, args: Any = None, **_kwargs: Any) -> None:
        if args and task_id:
            tokens[task_id] = JOB_ID.set(str(args[0]))

    @signals.task_postrun.connect(weak=False)
    def _postrun(task_id: str | None = None, **_kwargs: Any) -> None:
        token = tokens.pop(task_id or "", None)
        if token is not None:
            JOB_ID.reset(token)


class ServiceCollector:
    """Jobs by status, the broker queue and the solver time, read when scraped."""

    def __init__(self, settings: Settings, queue: JobQueue) -> None:
        self.settings, self.queue = settings, queue
        self.mark: datetime | None = None
        self.seen_at_mark: set[str] = set()
        self.solver: dict[tuple[str, str], list[float]] = {}

    def _solver_rows(self, db: Any) -> None:
        while True:
            stmt = select(Job.id, Job.finished_at, Job.solver_seconds, Job.scenario).where(
                Job.status == "succeeded", Job.solver_seconds.is_not(None)
            )
            if self.mark is not None:
                stmt = stmt.where(Job.finished_at >= self.mark)
            rows = list(db.execute(stmt.order_by(Job.finished_at, Job.id).limit(2000)))
            fresh = 0
            for job_id, finished, seconds, scenario in rows:
                if job_id in self.seen_at_mark:
                    continue
                fresh += 1
                scenario = scenario or {}
                key = (
                    str((scenario.get("vehicle") or {}).get("model", "unknown")),
                    str((scenario.get("track") or {}).get("model", "unknown")),
                )
                count_sum = self.solver.setdefault(key, [0.0, 0.0])
                count_sum[0] += 1
                count_sum[1] += float(seconds)
                if finished != self.mark:
                    self.mark, self.seen_at_mark = finished, set()
                self.seen_at_mark.add(job_id)
            if len(rows) < 2000 or fresh == 0:
                return

    def collect(self):
        from prometheus_client.core import GaugeMetricFamily, SummaryMetricFamily

        jobs = GaugeMetricFamily(
            "railvib_jobs", "Jobs in the database by status", labels=["status"]
        )
        solver = SummaryMetricFamily(
            "railvib_solver_seconds",
            "Solver time of succeeded jobs [s] by vehicle and track model",
            labels=["vehicle_model", "track_model"],
        )
        try:
            with session_scope(self.settings.sqlalchemy_url) as db:
                rows = db.execute(select(Job.status, func.count()).group_by(Job.status))
                counts = {status: n for status, n in rows}
                self._solver_rows(db)
            for status in STATUSES:
                jobs.add_metric([status], float(counts.get(status, 0)))
            for (vehicle, track), (count, total) in sorted(self.solver.items()):
                solver.add_metric([vehicle, track], count_value=count, sum_value=total)
        except Exception:
            log.exception("metrics: the database did not answer")
        yield jobs
        yield solver
        waiting = self.queue.waiting()
        up = GaugeMetricFamily("railvib_broker_up", "1 when the broker answers")
        up.add_metric([], 0.0 if waiting is None else 1.0)
        yield up
        if waiting is not None:
            depth = GaugeMetricFamily("railvib_queue_depth", "Messages waiting in the broker")
            depth.add_metric([], float(waiting))
            yield depth


class RequestMetrics:
    """ASGI middleware: request latency by route template, and the job id of the request
    in the logging context (from the path, or from the ``Location`` of a new job)."""

    def __init__(self, app: ASGIApp, latency: Histogram):
        self.app, self.latency = app, latency

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        match = _JOB_PATH.match(scope.get("path", ""))
        job_id = match.group(1) if match else None
        if job_id is None:  # the web page's deep link, /?job=<id>
            query = _JOB_QUERY.search(scope.get("query_string") or b"")
            job_id = query.group(1).decode() if query else None
        token = JOB_ID.set(job_id)
        status = 500
        start = time.perf_counter()

        async def sending(message: Message) -> None:
            nonlocal status
            if message["type"] == "http.response.start":
                status = message["status"]
                for key, value in message.get("headers") or []:
                    if key == b"location":
                        new = _JOB_PATH.match(value.decode("latin-1"))
                        if new:
                            JOB_ID.set(new.group(1))
            await send(message)

        try:
            await self.app(scope, receive, sending)
        finally:
            route = scope.get("route")
            template = getattr(route, "path", None) or "unmatched"
            self.latency.labels(scope.get("method", ""), template, str(status)).observe(
                time.perf_counter() - start
            )
            JOB_ID.reset(token)


def instrument(app: FastAPI) -> CollectorRegistry:
    """Add the latency middleware to ``app`` and its registry to ``app.state.metrics``
    (served by ``app.routes.metrics``); the app's settings and queue must be set."""
    from prometheus_client import CollectorRegistry, Histogram

    registry = CollectorRegistry()
    latency = Histogram(
        "railvib_http_request_duration_seconds",
        "HTTP request latency [s] by method, route template and status",
        ["method", "route", "status"],
        buckets=LATENCY_BUCKETS,
        registry=registry,
    )
    registry.register(ServiceCollector(app.state.settings, app.state.queue))
    app.state.metrics = registry
    app.add_middleware(RequestMetrics, latency=latency)
    return registry


def exposition(registry: CollectorRegistry) -> tuple[bytes, str]:
    """The registry in the Prometheus text format, and its media type."""
    from prometheus_client import CONTENT_TYPE_LATEST, generate_latest

    return generate_latest(registry), CONTENT_TYPE_LATEST
