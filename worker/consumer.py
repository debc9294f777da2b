"""The worker's own heartbeat in the database (``app.workers``), so ``/health`` reports
a missing consumer with 503 instead of ok (issue 13, item 7)."""

from __future__ import annotations

import logging
import os
import socket
import threading

from celery.signals import worker_ready, worker_shutting_down

from app.config import get_settings
from app.db import session_scope, utcnow
from app.workers import beat, forget
from worker.execution import claim_token

log = logging.getLogger(__name__)


class ConsumerBeat(threading.Thread):
    def __init__(self) -> None:
        super().__init__(daemon=True, name="railvib-consumer-beat")
        self.settings = get_settings()
        self.token, self.started = claim_token(), utcnow()
        self.stopped = threading.Event()

    def beat_once(self) -> None:
        with session_scope(self.settings.sqlalchemy_url, self.settings.db_options) as db:
            beat(db=db, token=self.token, hostname=socket.gethostname(), pid=os.getpid(),
                 started_at=self.started)  # fmt: skip

    def run(self) -> None:
        while True:
            try:
                self.beat_once()
            except Exception as exc:
                log.warning("worker heartbeat failed: %s", str(exc).splitlines()[0][:200])
            if self.stopped.wait(self.settings.consumer_heartbeat_s):
                return

    def stop(self) -> None:
        self.stopped.set()
        try:
            with session_scope(self.settings.sqlalchemy_url, self.settings.db_options) as db:
                forget(db=db, token=self.token)
        except Exception:
            log.warning("could not remove this worker's heartbeat row", exc_info=True)


_BEAT: ConsumerBeat | None = None


@worker_ready.connect
def _start_beat(**_kwargs: object) -> None:
    global _BEAT
    _BEAT = ConsumerBeat()
    _BEAT.start()


@worker_shutting_down.connect
def _stop_beat(**_kwargs: object) -> None:
    if _BEAT is not None:
        _BEAT.stop()
