"""Command-line parts of the shared service (issue 16): ``railvib keys``, ``railvib batch``,
``railvib beat`` and the start-up check of ``railvib serve`` for keyless access."""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

EXIT_OK, EXIT_FAILURE, EXIT_INVALID = 0, 1, 2


def add_commands(sub: Any) -> None:
    """Register ``keys``, ``batch`` and ``beat`` on the ``railvib`` sub-parsers."""
    from app.cli import _sub

    s = _sub(sub, "keys", "API keys of tenants (stored as hashes)",
             "examples:\n  railvib keys create tenant_a\n  railvib keys list\n"
             "  railvib keys revoke 3f2a")  # fmt: skip
    ks = s.add_subparsers(dest="keys_command", required=True, help="what to do with keys")
    k = ks.add_parser("create", help="make a key for a tenant; it is shown once")
    k.add_argument("tenant", help="tenant name (letters, digits, '_', '-')")
    k.set_defaults(func=cmd_keys_create)
    k = ks.add_parser("revoke", help="revoke a key by its id or its first characters")
    k.add_argument("key", help="the key's id or its first characters")
    k.set_defaults(func=cmd_keys_revoke)
    k = ks.add_parser("list", help="list keys (id, tenant, prefix, state)")
    k.set_defaults(func=cmd_keys_list)

    s = _sub(sub, "batch", "submit a batch (scenarios, sweep or study) to a server",
             "examples:\n  railvib batch sweep.json --wait -o summary.csv\n"
             "  RAILVIB_API_KEY=... railvib batch study.json --url http://host:8000")  # fmt: skip
    s.add_argument("file", help="a batch body (CONTRACT §6.3) as JSON")
    s.add_argument("--url", default=None,
                   help="server address (default: http://$RAILVIB_HOST:$RAILVIB_PORT, "
                   "127.0.0.1 and 8000 when unset)")  # fmt: skip
    s.add_argument("--key", help="API key (default: RAILVIB_API_KEY)")
    s.add_argument("--wait", action="store_true", help="wait for every member, with progress")
    s.add_argument("-o", "--output", help="with --wait: write the summary here (.csv or .json)")
    s.add_argument("--idempotency-key", help="send this Idempotency-Key")
    s.add_argument("--timeout", type=float, default=24 * 3600.0,
                   help="with --wait: seconds to wait at most (default one day)")  # fmt: skip
    s.add_argument("--poll", type=float, default=1.0,
                   help="with --wait: seconds between status polls (default 1)")  # fmt: skip
    s.set_defaults(func=cmd_batch)

    s = _sub(sub, "beat", "Celery beat: the sweep and the schedules",
             "one beat per deployment (railvib serve runs one itself).\nexample:\n"
             "  RAILVIB_BROKER_URL=redis://127.0.0.1:6379/0 railvib beat")  # fmt: skip
    s.set_defaults(func=cmd_beat)


def _tenant_ok(name: str) -> bool:
    import re

    from app.tenants import TENANT_PATTERN

    return re.match(TENANT_PATTERN, name) is not None


def cmd_keys_create(args: argparse.Namespace) -> int:
    from app.db import migrate, session_scope
    from app.tenants import create_key

    if not _tenant_ok(args.tenant):
        print(
            f"tenant: {args.tenant!r} is not 1-100 letters, digits, '_', '.', '-'", file=sys.stderr
        )
        return EXIT_INVALID
    migrate()
    with session_scope() as db:
        row, key = create_key(db=db, tenant=args.tenant)
        print(f"created key {row.id} for tenant {row.tenant} (shown once):", file=sys.stderr)
    print(key)
    return EXIT_OK


def cmd_keys_revoke(args: argparse.Namespace) -> int:
    from app.db import migrate, session_scope
    from app.tenants import revoke_key

    migrate()
    with session_scope() as db:
        rows = revoke_key(db=db, key_id_or_prefix=args.key)
        for r in rows:
            print(f"revoked {r.id} ({r.tenant}, {r.prefix}...)")
    if not rows:
        print(f"{args.key}: no such key", file=sys.stderr)
        return EXIT_INVALID
    return EXIT_OK


def cmd_keys_list(_args: argparse.Namespace) -> int:
    from app.config import get_settings
    from app.db import migrate, session_scope
    from app.tenants import configured_keys, list_keys

    migrate()
    with session_scope() as db:
        for r in list_keys(db=db):
            state = f"revoked {r.revoked_at:%Y-%m-%d %H:%M}" if r.revoked_at else "active"
            print(f"{r.id}  {r.tenant:20s}  {r.prefix}...  {state}")
    env = sorted(set(configured_keys(get_settings()).values()))
    if env:
        print(f"RAILVIB_API_KEYS: tenants {', '.join(env)}")
    return EXIT_OK


def cmd_beat(_args: argparse.Namespace) -> int:
    """Celery beat (``settings.beat_backend``, loaded by name: app/ never imports worker/)."""
    import importlib
    import os

    from app.cli import _exit_with_parent, starting

    with starting():  # no garbage collection until the beat runs
        from app.config import get_settings
        from app.db import migrate

        parent = os.environ.pop("RAILVIB_SERVE_PID", None)
        if parent and parent.isdigit():
            _exit_with_parent(int(parent))
        migrate()
        module, _, name = get_settings().beat_backend.partition(":")
        run = getattr(importlib.import_module(module), name)
    run()
    return EXIT_OK


def start_beat() -> Any:
    """``railvib beat`` as a child of ``railvib serve``, restarted if it dies (with the
    worker supervisor's backoff), so the sweep and the schedules keep running."""
    import os
    import subprocess

    from app.config import get_settings
    from app.supervise import WorkerSupervisor

    class BeatSupervisor(WorkerSupervisor):
        def _spawn(self) -> None:
            self.proc = subprocess.Popen(
                [sys.executable, "-m", "app.cli", "beat"],
                env=os.environ | {"RAILVIB_SERVE_PID": str(os.getpid())},
                start_new_session=True,
            )

        def stop(self) -> None:
            with self._lock:
                self.stopping.set()
                proc = self.proc
            if proc is not None:
                _stop_group(proc)

    supervisor = BeatSupervisor(get_settings())
    supervisor.name = "railvib-beat-supervisor"
    supervisor.start()
    return supervisor


def _stop_group(proc: Any, grace: float = 10.0) -> None:
    """SIGTERM a process group, then SIGKILL what is left."""
    import os
    import signal
    import subprocess

    try:
        os.killpg(proc.pid, signal.SIGTERM)
        proc.wait(timeout=grace)
    except subprocess.TimeoutExpired:
        pass
    except ProcessLookupError:
        return
    try:
        os.killpg(proc.pid, signal.SIGKILL)
    except ProcessLookupError:
        pass
    proc.wait()


def keyless_check(host: str) -> tuple[bool, str | None]:
    """(may serve, message): keyless is announced on loopback and refused elsewhere."""
    from app.config import get_settings
    from app.db import session_scope
    from app.tenants import DEFAULT_TENANT, is_loopback, keys_configured

    try:
        settings = get_settings()
        with session_scope() as db:
            keyed = keys_configured(settings, db)
    except ValueError as exc:
        return False, f"error: {exc}"
    if keyed:
        return True, None
    if is_loopback(host):
        return True, (
            f"no API keys configured: keyless access as tenant '{DEFAULT_TENANT}', "
            f"allowed because {host} is a loopback address"
        )
    return False, (
        f"error: refusing to serve on {host} without API keys; set RAILVIB_API_KEYS="
        "'tenant:key,...' or run 'railvib keys create TENANT' (keyless access is for "
        "127.0.0.1 only)"
    )


def _read_body(path: str) -> tuple[bytes | None, int]:
    from app.scenario_json import parse_json

    try:
        body = Path(path).read_bytes()
        parse_json(body)
    except FileNotFoundError:
        print(f"{path}: no such file", file=sys.stderr)
        return None, EXIT_INVALID
    except (ValueError, UnicodeDecodeError) as exc:
        print(f"(document): not valid JSON: {exc}", file=sys.stderr)
        return None, EXIT_INVALID
    return body, EXIT_OK


def cmd_batch(args: argparse.Namespace) -> int:
    import os

    import httpx

    body, status = _read_body(args.file)
    if body is None:
        return status
    headers = {"Content-Type": "application/json"}
    key = args.key or os.environ.get("RAILVIB_API_KEY")
    if key:
        headers["X-API-Key"] = key
    if args.idempotency_key:
        headers["Idempotency-Key"] = args.idempotency_key
    from app.cli import default_server_url, submit_status

    url = (args.url or default_server_url()).rstrip("/")
    try:
        with httpx.Client(base_url=url, timeout=120, headers=headers) as client:
            r = client.post("/v1/batches", content=body)
            if (status := submit_status(r)) != EXIT_OK:
                return status
            batch = r.json()
            print(batch["id"])
            if not args.wait:
                return EXIT_OK
            deadline = time.monotonic() + args.timeout
            last = None
            while batch["status"] in ("queued", "running"):
                if time.monotonic() > deadline:
                    print(f"error: batch {batch['id']} still {batch['status']}", file=sys.stderr)
                    return EXIT_FAILURE
                time.sleep(args.poll)
                batch = client.get(f"/v1/batches/{batch['id']}").json()
                c = batch["counts"]
                shown = (batch["status"], tuple(sorted(c.items())))
                if shown != last:
                    last = shown
                    print(
                        f"{batch['status']:9s} [{100 * batch['progress']:5.1f} %] "
                        + ", ".join(f"{n} {s}" for s, n in c.items() if n),
                        file=sys.stderr,
                        flush=True,
                    )
            if args.output:
                fmt = "csv" if args.output.endswith(".csv") else "json"
                s = client.get(f"/v1/batches/{batch['id']}/summary", params={"format": fmt})
                text = s.text if fmt == "csv" else json.dumps(s.json())
                Path(args.output).write_text(text, encoding="utf-8")
                print(f"wrote {args.output}", file=sys.stderr)
            if batch["status"] != "succeeded":
                print(f"batch {batch['id']} {batch['status']}: {batch['counts']}", file=sys.stderr)
                return EXIT_FAILURE
            return EXIT_OK
    except httpx.HTTPError as exc:
        print(f"error: cannot reach {url}: {exc}", file=sys.stderr)
        return EXIT_FAILURE
