"""The embedded queue under concurrent producer processes and a consumer (issue 13,
item 7: the worker died on ``JSONDecodeError`` reading a message still being written)."""

from __future__ import annotations

import multiprocessing
import uuid

from kombu import Connection

N_PRODUCERS, PER_PRODUCER = 4, 250


def _options(folder):
    for sub in ("in", "control"):
        (folder / sub).mkdir(parents=True, exist_ok=True)
    return {"data_folder_in": str(folder / "in"), "data_folder_out": str(folder / "in"),
            "control_folder": str(folder / "control"), "store_processed": False,
            "polling_interval": 0.0}  # fmt: skip


def _produce(transport, folder, name, k):
    with Connection(transport=transport, transport_options=_options(folder)) as conn:
        q = conn.SimpleQueue(name)
        for i in range(PER_PRODUCER):
            q.put({"job": f"{k}-{i}", "pad": "x" * 20000})
        q.close()


def race(transport, folder):
    """Producer processes put messages while this process takes them: (got, errors)."""
    name = f"railvib-{uuid.uuid4().hex[:8]}"
    ctx = multiprocessing.get_context("fork")
    procs = [ctx.Process(target=_produce, args=(transport, folder, name, k))
             for k in range(N_PRODUCERS)]  # fmt: skip
    got, errors = [], []
    with Connection(transport=transport, transport_options=_options(folder)) as conn:
        q = conn.SimpleQueue(name)
        for p in procs:
            p.start()
        idle = 0
        while len(got) + len(errors) < N_PRODUCERS * PER_PRODUCER and idle < 20:
            try:
                msg = q.get(timeout=0.25)
            except q.Empty:
                idle = idle + 1 if not any(p.is_alive() for p in procs) else 0
                continue
            except Exception as exc:  # what killed the worker
                errors.append(exc)
                continue
            got.append(msg.payload["job"])
            msg.ack()
        q.close()
    for p in procs:
        p.join()
    return got, errors


def test_no_message_is_read_half_written_or_lost(tmp_path):
    from worker.fs_transport import Transport

    got, errors = race(Transport, tmp_path)
    assert errors == []
    assert len(got) == len(set(got)) == N_PRODUCERS * PER_PRODUCER


def test_a_drain_ends_once_the_worker_shuts_down_and_waits_its_time_otherwise(
    tmp_path, monkeypatch
):
    """Celery's blocking loop drains this transport 2 s at a time and sees a warm shutdown
    only between drains: a drain ends within ~0.1 s of the shutdown flag (a warm
    shutdown's is its exit status 0, as Celery sets it), and without it waits out its
    timeout with no message, as kombu's, and returns a message that comes."""
    import threading
    import time

    from celery.worker import state

    with Connection(
        transport="worker.fs_transport:Transport", transport_options=_options(tmp_path)
    ) as conn:
        q = conn.SimpleQueue(f"railvib-{uuid.uuid4().hex[:8]}")
        q.consumer.register_callback(lambda body, message: message.ack())
        q.consumer.consume()
        t0 = time.monotonic()
        try:
            conn.drain_events(timeout=0.6)
        except TimeoutError:
            pass
        assert 0.55 < time.monotonic() - t0 < 1.5  # the whole wait, no shutdown asked
        monkeypatch.setattr(state, "should_stop", None)
        threading.Timer(0.2, lambda: setattr(state, "should_stop", 0)).start()
        t0 = time.monotonic()
        try:
            conn.drain_events(timeout=2.0)
        except TimeoutError:
            pass
        assert time.monotonic() - t0 < 1.0  # ended after the flag, not after 2 s
        monkeypatch.setattr(state, "should_stop", None)
        q.put({"job": "a"})
        conn.drain_events(timeout=2.0)  # delivered, no TimeoutError
        q.close()
