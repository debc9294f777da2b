"""Celery tasks: thin wrappers around :func:`worker.execution.execute`."""

from __future__ import annotations

import worker.consumer  # noqa: F401  (the worker heartbeat signals, in every worker)
from worker.celery_app import TASK_NAME, celery_app
from worker.execution import execute


@celery_app.task(name=TASK_NAME, acks_late=True, reject_on_worker_lost=True)
def run_job(job_id: str) -> str:
    """Run one job; the outcome (time limits included) is recorded in its database row."""
    return execute(job_id)
