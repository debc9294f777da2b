"""The Celery implementation of the queue port (:class:`app.queue.JobQueue`)."""

from __future__ import annotations

import logging
import time

from app.config import Settings
from worker.celery_app import QUEUE, TASK_NAME, make_celery

log = logging.getLogger(__name__)


class CeleryQueue:
    """Job ids sent to the ``railvib`` queue of the Celery broker in ``settings``."""

    def __init__(self, settings: Settings):
        self.settings = settings
        self.app = make_celery(settings)
        #: after a failed publish, skip publishing until then (monotonic s): with the
        #: broker down, a submit costs one bounded attempt, not one per request
        self._down_until = 0.0

    def send(self, job_id: str) -> bool:
        """Publish within ~2 broker timeouts; False when the broker is down (the job row
        is committed and ``queued``: the sweep sends it once the broker answers)."""
        if time.monotonic() < self._down_until:
            log.info("broker down: job %s left for the sweep", job_id)
            return False
        try:
            self.app.send_task(
                TASK_NAME,
                args=[job_id],
                queue=QUEUE,
                retry=True,
                retry_policy={
                    "max_retries": 1,
                    "interval_start": 0.1,
                    "interval_step": 0.2,
                    "interval_max": 0.2,
                },  # fmt: skip
            )
            self._down_until = 0.0
            return True
        except Exception as exc:
            self._down_until = time.monotonic() + self.settings.broker_down_s
            reason = str(exc).splitlines()[0][:200] if str(exc) else type(exc).__name__
            log.warning("could not send job %s to the broker (%s); the sweep will retry",
                        job_id, reason)  # fmt: skip
            return False

    def waiting(self) -> int | None:
        """Messages in the queue (0 before it exists); None, within about one broker
        timeout, when the broker does not answer."""
        try:
            with self.app.connection_for_write() as conn:
                conn.ensure_connection(max_retries=1, interval_start=0, interval_step=0.1,
                                       timeout=self.settings.broker_timeout_s)  # fmt: skip
                try:
                    declared = conn.default_channel.queue_declare(queue=QUEUE, passive=True)
                except conn.channel_errors:
                    return 0  # the queue does not exist yet: nothing is waiting
                return int(declared.message_count)
        except Exception:
            return None

    def consume(self) -> None:
        """A Celery worker on the ``railvib`` queue in this process, until it is stopped
        (SIGTERM: warm shutdown). Started as ``celery worker`` starts it (``app.Worker``)
        without Celery's command line, whose import (click, its REPL, the amqp
        commands) cost ~0.27 s of CPU at every worker start."""
        import worker.consumer  # noqa: F401  (connects the worker heartbeat signals)
        from worker.celery_app import celery_app  # the app the tasks are registered on

        celery_app.Worker(**worker_options(self.settings)).start()


def worker_options(settings: Settings) -> dict:
    """What ``celery worker --loglevel=INFO --concurrency=N --pool=prefork
    --without-mingle --without-gossip --without-heartbeat -Q railvib`` passes on."""
    return {
        "loglevel": "INFO",
        "concurrency": settings.worker_concurrency,
        "pool_cls": "prefork",
        "without_mingle": True,
        "without_gossip": True,
        "without_heartbeat": True,
        "queues": [QUEUE],
    }
