"""kombu's filesystem transport (the embedded queue), made safe for concurrent use.

kombu writes a message in place under its final name, so a consumer polling the folder
can move and read a file that is still empty or half written; the worker then died on
``JSONDecodeError`` (issue 13, item 7). Here a message is written under a name the
consumer ignores and renamed to its final name once complete (``os.replace`` is atomic
within a folder); a message that still cannot be decoded is logged and dropped, not
fatal: its job row stays ``queued`` and the sweep sends it again.

This transport has no event loop, so the Celery worker consumes it with its blocking
loop, which drains for 2 s at a time and sees a warm shutdown (SIGTERM) only between
two drains: a drain here returns as soon as a shutdown is asked for (checked every
``STOP_CHECK_S``), so a stopping worker starts its drain at once instead of up to 2 s
later.
"""

from __future__ import annotations

import logging
import os
import uuid
from time import monotonic

from kombu.transport import filesystem
from kombu.transport.virtual import Empty
from kombu.utils.encoding import str_to_bytes
from kombu.utils.json import dumps

log = logging.getLogger(__name__)

#: how often a drain checks whether the worker is shutting down [s]
STOP_CHECK_S = 0.1


def _worker_stopping() -> bool:
    """A warm or cold shutdown of this process's Celery worker was asked for (as
    ``celery.worker.state.maybe_shutdown`` reads the flags: a warm shutdown's is its
    exit status, 0)."""
    from celery.worker import state

    return any(flag is not None and flag is not False
               for flag in (state.should_stop, state.should_terminate))  # fmt: skip


class Channel(filesystem.Channel):
    def _put(self, queue: str, payload: dict, **kwargs: object) -> None:
        name = f"{int(round(monotonic() * 1000))}_{uuid.uuid4()}.{queue}.msg"
        final = os.path.join(self.data_folder_out, name)
        partial = os.path.join(self.data_folder_out, f"_partial_{name}.tmp")
        try:
            with open(partial, "wb") as f:
                f.write(str_to_bytes(dumps(payload)))
            os.replace(partial, final)
        except OSError as exc:
            raise filesystem.ChannelError(f"Cannot add file {final!r} to directory") from exc

    def _get(self, queue: str) -> dict:
        try:
            return super()._get(queue)
        except ValueError as exc:  # undecodable message: drop it, keep consuming
            log.error("dropped an unreadable message of queue %s: %s", queue, exc)
            raise Empty() from None


class Transport(filesystem.Transport):
    Channel = Channel

    def drain_events(self, connection: object, timeout: float | None = None) -> None:
        """Wait up to ``timeout`` s (``None``: for ever) for a message, as kombu's, but
        in slices of ``STOP_CHECK_S``, ending early (``TimeoutError``, as at the end
        of the wait) once the worker is shutting down."""
        if timeout is not None and timeout <= STOP_CHECK_S:
            return super().drain_events(connection, timeout=timeout)
        deadline = None if timeout is None else monotonic() + timeout
        while True:
            left = STOP_CHECK_S if deadline is None else min(STOP_CHECK_S, deadline - monotonic())
            try:
                return super().drain_events(connection, timeout=max(left, 0.0))
            except TimeoutError:
                if (deadline is not None and monotonic() >= deadline) or _worker_stopping():
                    raise
