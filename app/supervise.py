"""``railvib serve``'s worker process: started, restarted when it dies, drained on stop.

Issue 13: the embedded worker died and nothing noticed (item 7); SIGTERM killed a running
job, which was re-run only ~68 s after the restart (item 11). Here:
- a worker that exits unasked is seen at once (on a pidfd of it) and restarted after a
  logged backoff (``restart_backoff_s``, 1 s, doubling to 30 s);
- stopping sends SIGTERM to the worker's main process only (Celery's warm shutdown: it
  takes no new job and lets the running one finish), waits up to ``drain_timeout_s``,
  then hands the jobs still running in that process group back to the queue at once
  (``queued``, the interrupted attempt not counted, sent again) before killing the group.
"""

from __future__ import annotations

import logging
import os
import select
import signal
import socket
import subprocess
import sys
import threading
import time

from sqlalchemy import update

from app.blas_threads import ONE_BLAS_THREAD
from app.config import Settings
from app.db import Job, session_scope, utcnow
from app.proc_tree import children_files
from app.queue import load_queue

log = logging.getLogger(__name__)


def processes(
    *, parent: int | None = None, group: int | None = None, zombies: bool = False
) -> list[int]:
    """The PIDs of this host's processes with parent ``parent`` and/or in process group
    ``group`` (Linux ``/proc``; zombies left out unless ``zombies``).

    With ``parent`` the candidates are its threads' ``/proc/PID/task/TID/children``
    (Linux 3.5+), else every process of the host: ~0.1 ms instead of ~10-33 ms for a
    host's ~130 processes at load ~9 (a stat read per process, once through pathlib)."""
    candidates = children_files(parent) if parent is not None else None
    if candidates is None:
        try:
            candidates = [int(n) for n in os.listdir("/proc") if n.isdigit()]
        except OSError:
            return []
    out = []
    for pid in candidates:
        try:
            with open(f"/proc/{pid}/stat") as f:
                state, ppid, pgid = f.read().rsplit(")", 1)[1].split()[:3]
        except (OSError, ValueError):
            continue
        if state == "Z" and not zombies:
            continue
        if (parent is None or int(ppid) == parent) and (group is None or int(pgid) == group):
            out.append(pid)
    return out


def _group_pids(pgid: int) -> list[int]:
    """The live processes of process group ``pgid``."""
    return processes(group=pgid)


def requeue_jobs_of(pids: list[int], settings: Settings) -> list[str]:
    """Give the jobs that processes ``pids`` of this host run back to the queue."""
    host = socket.gethostname()
    claims = [f"{host}:{pid}" for pid in pids]
    if not claims:
        return []
    now = utcnow()
    with session_scope(settings.sqlalchemy_url, settings.db_options) as db:
        ids = list(
            db.scalars(
                update(Job)
                .where(Job.status == "running", Job.claimed_by.in_(claims))
                .values(status="queued", attempts=Job.attempts - 1, claimed_by=None,
                        claim_token=None, enqueued_at=now, updated_at=now,
                        progress=0.0, progress_message="requeued: the worker was stopped")
                .returning(Job.id)
            )
        )  # fmt: skip
    if not ids:  # the usual stop: no queue (Celery's import, ~0.3 s of CPU) is loaded
        return []
    queue = load_queue(settings)
    for job_id in ids:
        queue.send(job_id)
    log.warning("requeued %d job(s) of the stopped worker: %s", len(ids), ", ".join(ids))
    return ids


class WorkerSupervisor(threading.Thread):
    """Runs ``railvib worker`` in a process group of its own and keeps it running."""

    def __init__(self, settings: Settings):
        super().__init__(daemon=True, name="railvib-worker-supervisor")
        self.settings = settings
        self.proc: subprocess.Popen | None = None
        self.stopping = threading.Event()
        self._lock = threading.Lock()

    def _spawn(self) -> None:
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "app.cli", "worker"],
            env=ONE_BLAS_THREAD | os.environ | {"RAILVIB_SERVE_PID": str(os.getpid())},
            start_new_session=True,
        )
        log.info("worker started (pid %d)", self.proc.pid)

    def _wait_exit(self, timeout: float) -> None:
        """Wait up to ``timeout`` s for the process to exit: on a pidfd of it, readable
        once it has exited (Linux 5.3), else (no pidfd) for ``timeout`` (or a stop)."""
        proc = self.proc
        if proc is None:
            return
        try:
            fd = os.pidfd_open(proc.pid)
        except ProcessLookupError:
            return  # reaped already
        except (AttributeError, OSError):
            self.stopping.wait(timeout)
            return
        try:
            select.select([fd], [], [], timeout)
        finally:
            os.close(fd)

    def run(self) -> None:
        backoff = first = self.settings.restart_backoff_s
        with self._lock:
            self._spawn()
        while not self.stopping.is_set():
            self._wait_exit(0.5)
            with self._lock:
                if self.stopping.is_set() or self.proc is None:
                    return
                status = self.proc.poll()
                if status is None:
                    continue
                started = time.monotonic()
                log.error("worker exited unexpectedly (status %s); restarting in %g s",
                          status, backoff)  # fmt: skip
            _kill_group(self.proc.pid)  # pool children of a worker that died
            if self.stopping.wait(backoff):
                return
            with self._lock:
                if self.stopping.is_set():
                    return
                self._spawn()
            backoff = first if time.monotonic() - started > 60 else min(2 * backoff, 30.0)

    def stop(self) -> None:
        """Drain the worker (see the module docstring) and end its process group."""
        with self._lock:
            self.stopping.set()
            proc = self.proc
        if proc is None:
            return
        group = _group_pids(proc.pid)
        try:
            os.kill(proc.pid, signal.SIGTERM)  # warm shutdown of the main process only
            proc.wait(timeout=self.settings.drain_timeout_s)
        except subprocess.TimeoutExpired:
            log.warning("worker still busy after %g s: requeueing its jobs",
                        self.settings.drain_timeout_s)  # fmt: skip
        except ProcessLookupError:
            pass
        group = sorted(set(group) | set(_group_pids(proc.pid)))
        try:
            requeue_jobs_of(group, self.settings)
        except Exception:
            log.exception("could not requeue the stopped worker's jobs (the sweep will)")
        _kill_group(proc.pid)
        proc.wait()


def _kill_group(pgid: int) -> None:
    try:
        os.killpg(pgid, signal.SIGKILL)
    except ProcessLookupError:
        pass
