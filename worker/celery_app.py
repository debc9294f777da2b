"""The Celery application: Redis in production, kombu's filesystem transport embedded.

Delivery settings (DESIGN §1, issue 2): late acknowledgement with rejection on a lost
worker, so a killed worker's job goes back to the queue; prefetch of one; a hard time
limit below the broker's visibility timeout; no result backend (job state lives in the
database).
"""

from __future__ import annotations

from celery import Celery

from app.config import Settings, get_settings
from app.observability import celery_hooks

TASK_NAME = "railvib.run_job"
QUEUE = "railvib"


def transport_options(settings: Settings) -> dict:
    if settings.broker_url.startswith("filesystem"):
        folder = settings.queue_dir
        for sub in ("messages", "control"):
            (folder / sub).mkdir(parents=True, exist_ok=True)
        return {
            "data_folder_in": str(folder / "messages"),
            "data_folder_out": str(folder / "messages"),
            "control_folder": str(folder / "control"),
            "store_processed": False,
            # the virtual transport polls its folder; its default of 1 s is the whole
            # pick-up latency of a job (benchmarks/bench_queue.py)
            "polling_interval": 0.05,
        }
    return {
        "visibility_timeout": settings.visibility_timeout_s,
        # a publish or a check on a frozen Redis ends after this (issue 13, item 5)
        "socket_timeout": settings.broker_timeout_s,
        "socket_connect_timeout": settings.broker_timeout_s,
    }


def make_celery(settings: Settings | None = None, *, tasks: bool = True) -> Celery:
    """The Celery app of ``settings``; ``tasks=False``: without the task modules that a
    worker (Celery's loader at its start) imports, for ``railvib beat``, which sends
    nothing by task name (:mod:`worker.beat` runs its entries itself) and so does not
    import the job execution, numpy and the schemas behind them."""
    settings = settings or get_settings()
    include = ["worker.tasks"] if tasks else []
    app = Celery("railvib", broker=settings.broker_url, include=include)
    embedded = settings.broker_url.startswith("filesystem")
    app.conf.update(
        broker_transport="worker.fs_transport:Transport" if embedded else None,
        broker_transport_options=transport_options(settings),
        broker_connection_retry_on_startup=True,
        # a worker whose broker went away reconnects forever, logging each backoff
        # (Celery's default gives up after 100 tries and the worker exits)
        broker_connection_retry=True,
        broker_connection_max_retries=None,
        broker_channel_error_retry=True,
        task_default_queue=QUEUE,
        task_acks_late=True,
        task_reject_on_worker_lost=True,
        worker_prefetch_multiplier=1,
        # a pool child that died (killed, out of memory) has its job rejected and sent
        # again after this wait for a result it may have sent before it died (Celery's
        # default 10 s: the whole delay of a killed job's second attempt). Results go to
        # the database, not through the pool, and the pipe delivers within milliseconds;
        # a job rejected although its child had ended it is delivered again and found
        # finished (worker.execution). The embedded worker's pool (billiard's, checked
        # every 0.8 s) sees the loss at its next check and the wait's end at the one after
        # that: 1 s made that the second check after (1.6-2.4 s from the kill to the
        # requeue), 0.1 s the first (0.8-1.6 s)
        worker_lost_wait=0.1,
        task_time_limit=settings.job_time_limit_s,
        task_soft_time_limit=max(settings.job_time_limit_s - 10, 5),
        task_ignore_result=True,
        result_backend=None,
        # task events for Flower (docker-compose.yml); the embedded filesystem transport
        # has no fanout exchange to carry them
        worker_send_task_events=not embedded,
        task_send_sent_event=not embedded,
        worker_enable_remote_control=not embedded,
        worker_hijack_root_logger=False,
        task_serializer="json",
        accept_content=["json"],
    )
    return app


celery_app = make_celery()
celery_hooks()  # JSON logs, the job id on every line of a task
# the worker's heartbeat signals (worker.consumer) are connected by the worker alone
# (worker.queue.CeleryQueue.consume, worker.tasks): beat and the API's publisher do not
# import it, nor the job execution and numpy behind it (~0.2 s of CPU at each start)
