"""Celery beat with its schedule in the database (issue 16).

One beat process runs, however many API processes and workers there are. Its scheduler
(:class:`DatabaseScheduler`) holds two kinds of entries:

- the periodic sweep (``app.sweep.sweep_once`` and the followers of identical
  scenarios, ``app.reuse.resolve_waiting``) every ``sweep_interval_s``; it moved here
  from the API processes so that there is one sweep, not one per API process;
- one entry per enabled row of the ``schedules`` table, a ``crontab`` read in UTC;
  the rows are re-read every ``beat_reload_s``, so schedules created or deleted through
  the API take effect without a restart.

Both run inside the beat process (they are short database work and broker sends), so a
queue full of long jobs cannot delay them. ``last_run_at`` of a schedule is persisted in
its row by :func:`app.schedules.fire`, which claims each run by compare-and-set.
"""

from __future__ import annotations

import logging
import time
from datetime import timedelta
from typing import Any

from celery.beat import ScheduleEntry, Scheduler
from celery.schedules import schedule as every

from app.config import get_settings

log = logging.getLogger(__name__)
SWEEP = "railvib.sweep"
SCHEDULE_PREFIX = "schedule:"


def sweep_and_resolve(settings: Any, queue: Any) -> None:
    """One sweep pass, then the followers whose source job has ended."""
    from app.db import session_scope
    from app.reuse import resolve_waiting
    from app.sweep import sweep_once

    sweep_once(settings, queue)
    with session_scope(settings.sqlalchemy_url, settings.db_options) as db:
        to_send = resolve_waiting(db=db)
    for job_id in to_send:
        queue.send(job_id)


class DatabaseScheduler(Scheduler):
    """A beat scheduler whose entries come from the ``schedules`` table."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        from app.queue import load_queue

        self.settings = get_settings()
        self.queue = load_queue(self.settings)
        self._loaded_at = -1e9
        self._sweep_entry: ScheduleEntry | None = None
        self._reserved: dict[str, Any] = {}
        super().__init__(*args, **kwargs)

    def setup_schedule(self) -> None:
        self._reload()

    def _reload(self) -> None:
        from sqlalchemy import select

        from app.db import session_scope
        from app.schedules import Schedule, parse_cron

        if self._sweep_entry is None:
            self._sweep_entry = ScheduleEntry(
                name=SWEEP,
                task=SWEEP,
                schedule=every(timedelta(seconds=self.settings.sweep_interval_s)),
                app=self.app,
            )
        entries: dict[str, ScheduleEntry] = {SWEEP: self.data.get(SWEEP, self._sweep_entry)}
        try:
            with session_scope(self.settings.sqlalchemy_url, self.settings.db_options) as db:
                rows = list(db.scalars(select(Schedule).where(Schedule.enabled.is_(True))))
                for row in rows:
                    try:
                        cron = parse_cron(row.cron)
                    except ValueError:
                        log.error("schedule %s has a bad cron %r; skipped", row.id, row.cron)
                        continue
                    cron.app = self.app
                    name = SCHEDULE_PREFIX + row.id
                    entries[name] = ScheduleEntry(
                        name=name,
                        task="railvib.run_schedule",
                        schedule=cron,
                        args=(row.id,),
                        last_run_at=row.last_run_at or row.created_at,
                        app=self.app,
                    )
        except Exception:
            log.exception("could not read the schedules; keeping the previous ones")
            return
        self.data = entries
        self._loaded_at = time.monotonic()

    @property
    def schedule(self) -> dict[str, ScheduleEntry]:
        if time.monotonic() - self._loaded_at > self.settings.beat_reload_s:
            self._reload()
        return self.data

    def apply_entry(self, entry: ScheduleEntry, producer: Any = None) -> None:
        try:
            if entry.name == SWEEP:
                sweep_and_resolve(self.settings, self.queue)
            elif entry.name.startswith(SCHEDULE_PREFIX):
                from app.schedules import fire

                claimed = self._reserved.pop(entry.name, None)
                batch = fire(entry.args[0], entry.last_run_at, self.settings, self.queue.send,
                             new_last_run=claimed)  # fmt: skip
                if batch:
                    log.info("schedule %s ran: batch %s", entry.args[0], batch)
        except Exception:
            log.exception("beat entry %s failed", entry.name)

    def reserve(self, entry: ScheduleEntry) -> ScheduleEntry:
        # the run's time goes into the row too, so the row and the heap agree on it
        new_entry = self.data[entry.name] = next(entry)
        self._reserved[entry.name] = new_entry.last_run_at
        return new_entry


def run_beat() -> None:
    """The beat service in this process (``railvib beat``)."""
    from worker.celery_app import make_celery

    settings = get_settings()
    max_interval = min(settings.sweep_interval_s, settings.beat_reload_s, 5.0)
    make_celery(settings, tasks=False).Beat(
        scheduler=DatabaseScheduler, max_interval=max_interval, loglevel="INFO", quiet=True
    ).run()
