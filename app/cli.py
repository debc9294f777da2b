"""The ``railvib`` command line (CONTRACT §4).

Exit status: 0 success, 2 invalid input (the errors on stderr as ``field path: message``),
1 any other failure.
"""

from __future__ import annotations

import argparse
import gc
import json
import os
import signal
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any, NoReturn

EXIT_OK, EXIT_FAILURE, EXIT_INVALID = 0, 1, 2


def _print_errors(errors: list[tuple[str, str]]) -> None:
    for path, message in errors:
        print(f"{path}: {message}", file=sys.stderr)


def _load(path: str) -> tuple[dict[str, Any] | None, int]:
    from app.schema import ScenarioError, load_scenario

    try:
        return load_scenario(path), EXIT_OK
    except FileNotFoundError:
        print(f"{path}: no such file", file=sys.stderr)
        return None, EXIT_INVALID
    except (OSError, UnicodeDecodeError) as exc:
        print(f"{path}: cannot read: {exc}", file=sys.stderr)
        return None, EXIT_INVALID
    except ScenarioError as exc:
        _print_errors(exc.errors)
        return None, EXIT_INVALID


def cmd_validate(args: argparse.Namespace) -> int:
    scenario, status = _load(args.scenario)
    if scenario is None:
        return status
    print(f"{args.scenario}: valid")
    return EXIT_OK


class _ProgressPrinter:
    def __init__(self, quiet: bool):
        self.quiet, self.last = quiet, ""

    def __call__(self, fraction: float, message: str) -> None:
        if self.quiet or message == self.last:
            return
        self.last = message
        print(f"[{100 * fraction:5.1f} %] {message}", file=sys.stderr, flush=True)


def cmd_run(args: argparse.Namespace) -> int:
    scenario_si, status = _load(args.scenario)
    if scenario_si is None:
        return status
    from app.documents import document_from_result
    from app.schema import solver_scenario
    from solver.chain import run
    from solver.errors import SolverError

    try:
        result = run(solver_scenario(scenario_si), progress=_ProgressPrinter(args.quiet))
        doc = document_from_result(scenario_si, result, arrays=True)
    except SolverError as exc:
        print(f"error: {type(exc).__name__}: {exc}", file=sys.stderr)
        return EXIT_FAILURE
    except Exception as exc:  # a bug: say so, exit 1 as the contract asks
        print(f"internal error: {type(exc).__name__}: {exc}", file=sys.stderr)
        return EXIT_FAILURE
    text = result_json(doc)
    if args.output:
        Path(args.output).write_bytes(text)
        print(f"wrote {args.output} ({len(doc['series'])} series)", file=sys.stderr)
    else:
        sys.stdout.write(text.decode("utf-8") + "\n")
    return EXIT_OK


def _as_lists(value: Any) -> Any:
    """A numpy array (or scalar) the JSON writer does not take itself, as Python's."""
    if hasattr(value, "tolist"):
        return value.tolist()
    raise TypeError(f"not JSON serialisable: {type(value).__name__}")


def result_json(doc: dict[str, Any]) -> bytes:
    """The result document as UTF-8 JSON: by orjson when installed (the float formatting
    of ``json.dumps`` costs ~1-2 us per number: 2-5 s for the 2 x 10^6 numbers of a
    2 x 10^5-step time-domain run, issue 11; orjson's is ~20x faster and gives the
    same numbers, shortest round-trip form), else by ``json.dumps``. Series values may
    be float64 numpy arrays (``document_from_result(..., arrays=True)``): orjson writes
    them as it writes lists of floats, byte for byte, without the lists. Non-finite
    numbers never reach it (series are checked, the summary is made JSON-safe:
    :mod:`app.documents`); ``json.dumps`` still refuses them."""
    try:
        import orjson
    except ImportError:  # pragma: no cover - the dependency is declared
        return json.dumps(doc, allow_nan=False, default=_as_lists).encode("utf-8")
    return orjson.dumps(doc, default=_as_lists, option=orjson.OPT_SERIALIZE_NUMPY)


def cmd_migrate(_args: argparse.Namespace) -> int:
    from app.db import migrate

    migrate()
    return EXIT_OK


def _exit_with_parent(parent: int) -> None:
    """End this worker's process group (pool children included) once ``parent`` is gone.

    ``railvib serve`` starts its worker in a group of its own; if serve dies without
    stopping it (killed, or a warm shutdown that hangs after a pool child was lost),
    the worker must not live on as an orphan. Its jobs are not lost: their rows stay
    ``running`` without a heartbeat and the sweep re-sends them.
    """
    import select
    import threading

    def watch() -> None:
        # a pidfd of the parent turns readable when it exits (Linux 5.3): the group ends
        # at once, not up to a 1 s poll later (the fallback elsewhere). Opened, then
        # checked: a parent that died before the open is no longer this one's parent.
        try:
            fd = os.pidfd_open(parent)
        except (AttributeError, OSError):
            fd = None
        if fd is not None and os.getppid() == parent:
            select.select([fd], [], [])
        while os.getppid() == parent:
            time.sleep(1.0)
        os.killpg(os.getpgrp(), signal.SIGKILL)

    threading.Thread(target=watch, daemon=True, name="parent-watch").start()


@contextmanager
def starting() -> Iterator[None]:
    """No cyclic garbage collection while a long-running command starts (its imports,
    settings, migration check), then the heap made so far frozen (``gc.freeze``: left out
    of every later collection) and collection enabled as before. The imports of
    ``serve`` make ~200 000 objects, nearly none of them garbage, which each collection
    walked again (dozens of young and two full collections during the start, and every
    full one after it); enabled without the freeze, the first collection walked them all
    at once (no saving, measured). What garbage the start makes stays: ~1 100 of serve's
    ~193 000 objects, ~4 700 when it ran Alembic's migration (a new database), +1-2 MB of
    its 114 MB resident at /health (measured); collecting it first would cost a full
    collection, ~0.05 s of CPU, half the saving. Enabled again before the command's
    loop and before anything forks (the worker's pool children, the figure processes).
    Frozen only in a process of its own (:func:`program`), not where a test calls
    :func:`main` in its process, whose heap is not the command's."""
    enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if _OWN_PROCESS[0]:
            gc.freeze()
        if enabled:
            gc.enable()


#: set by :func:`program`: this process runs the command alone (see :func:`starting`)
_OWN_PROCESS = [False]


def cmd_worker(_args: argparse.Namespace) -> int:
    with starting():
        from app.config import get_settings
        from app.db import migrate

        parent = os.environ.pop("RAILVIB_SERVE_PID", None)
        if parent and parent.isdigit():
            _exit_with_parent(int(parent))
        from app.queue import load_queue

        settings = get_settings()
        if settings.worker_nice:  # the pool's children inherit it
            os.nice(settings.worker_nice)
        migrate()
        queue = load_queue(settings)
    queue.consume()
    return EXIT_OK


def cmd_serve(args: argparse.Namespace) -> int:
    """API and a worker process on the embedded default (or what RAILVIB_* say)."""

    with starting():  # until the API is made (below)
        from app.cli_service import keyless_check, start_beat
        from app.config import get_settings
        from app.db import migrate
        from app.observability import configure_logging
        from app.supervise import WorkerSupervisor
        from app.tenants import is_loopback

        # the service's own messages (sweep re-sends, database and broker outages, worker
        # restarts) go to stderr beside uvicorn's, as JSON lines with the job id
        # (RAILVIB_LOG_FORMAT=text for plain text); uvicorn's loggers propagate to it
        configure_logging()
        settings = get_settings()
        migrate()
        may_serve, message = keyless_check(args.host)
        if message:
            print(message, file=sys.stderr, flush=True)
        if not may_serve:
            return EXIT_INVALID
        supervisor = None if args.no_worker else WorkerSupervisor(settings)
        if supervisor is not None:
            supervisor.start()
        # the sweep and the schedules (worker/beat.py): one beat per deployment
        beat = None if args.no_beat else start_beat()
        print(
            f"railvib serving on http://{args.host}:{args.port} "
            f"(database {settings.sqlalchemy_url.split('://')[0]}, broker "
            f"{settings.broker_url.split('://')[0]})",
            file=sys.stderr,
            flush=True,
        )
        # the API (FastAPI, the schema, uvicorn) is imported once serve may serve, while the
        # worker and beat start (a refused serve exits without it; the worker and beat end
        # with this process if the import fails)
        import uvicorn

        from app.api import create_app

    # uvicorn re-raises the SIGTERM it caught once it has shut down: with the default
    # handler that ends this process before the worker is drained. This handler makes
    # the re-raised signal a no-op, so the drain below runs.
    signal.signal(signal.SIGTERM, lambda *_: None)
    try:
        if args.api_workers > 1:  # processes of their own, each making its app (serve_app)
            os.environ["RAILVIB_HOST"] = args.host  # the keyless decision of each process
            uvicorn.run("app.api:serve_app", factory=True, workers=args.api_workers,
                        host=args.host, port=args.port, log_level="info",
                        log_config=None)  # fmt: skip
        else:
            with starting():
                app = create_app(settings, sweep=False, allow_keyless=is_loopback(args.host))
            uvicorn.run(app, host=args.host, port=args.port, log_level="info", log_config=None)
    finally:
        _stop_together([s for s in (beat, supervisor) if s is not None])
    return EXIT_OK


def _stop_together(supervisors: list[Any]) -> None:
    """Stop the beat and the worker at the same time (each a SIGTERM and a wait: the
    worker's drain need not wait for the beat's exit, ~0.7 s)."""
    import threading

    threads = [threading.Thread(target=s.stop, name=f"stop-{s.name}") for s in supervisors]
    for t in threads:
        t.start()
    for t in threads:
        t.join()


def submit_status(r: Any) -> int:
    """The exit status of a submission's answer ``r`` (an httpx response): ``EXIT_OK`` for
    202; a 422's field errors printed, ``EXIT_INVALID``; anything else printed,
    ``EXIT_FAILURE``."""
    if r.status_code == 422:
        for e in r.json().get("errors", []):
            print(f"{e['field']}: {e['message']}", file=sys.stderr)
        return EXIT_INVALID
    if r.status_code != 202:
        print(f"error: HTTP {r.status_code}: {r.text[:500]}", file=sys.stderr)
        return EXIT_FAILURE
    return EXIT_OK


def default_server_url() -> str:
    """``http://RAILVIB_HOST:RAILVIB_PORT`` (defaults 127.0.0.1 and 8000), the address
    ``railvib serve`` listens on; a wildcard host (0.0.0.0, ::) is reached on 127.0.0.1."""
    host = os.environ.get("RAILVIB_HOST", "").strip() or "127.0.0.1"
    if host in ("0.0.0.0", "::", "[::]"):
        host = "127.0.0.1"
    if ":" in host and not host.startswith("["):
        host = f"[{host}]"
    port = os.environ.get("RAILVIB_PORT", "").strip() or "8000"
    return f"http://{host}:{port}"


def cmd_submit(args: argparse.Namespace) -> int:
    import httpx

    from app.profile_files import inline_profile_files
    from app.scenario_json import ScenarioError, parse_json

    try:
        body = Path(args.scenario).read_bytes()
        doc = parse_json(body)
        inlined = inline_profile_files(doc, Path(args.scenario).parent)
        if inlined is not doc:  # measured roughness files are sent inline
            body = json.dumps(inlined).encode()
    except FileNotFoundError:
        print(f"{args.scenario}: no such file", file=sys.stderr)
        return EXIT_INVALID
    except ScenarioError as exc:
        _print_errors(exc.errors)
        return EXIT_INVALID
    except ValueError as exc:
        print(f"(document): not valid JSON: {exc}", file=sys.stderr)
        return EXIT_INVALID
    url = (args.url or default_server_url()).rstrip("/")
    # connection failures are retried by the transport; reads and 5xx by _poll below
    transport = httpx.HTTPTransport(retries=3)
    try:
        with httpx.Client(base_url=url, timeout=60, transport=transport) as client:
            headers = {"Content-Type": "application/json"}
            if key := (args.key or os.environ.get("RAILVIB_API_KEY")):
                headers["X-API-Key"] = key
                client.headers["X-API-Key"] = key
            r = client.post("/v1/jobs", content=body, headers=headers)
            if (status := submit_status(r)) != EXIT_OK:
                return status
            job = r.json()
            print(job["id"])
            if not args.wait:
                return EXIT_OK
            return _wait(client, url, job, args)
    except httpx.HTTPError as exc:
        print(f"error: cannot reach {url}: {exc}", file=sys.stderr)
        return EXIT_FAILURE


def cmd_plot(args: argparse.Namespace) -> int:
    from app.plots import plot_document

    try:
        doc = json.loads(Path(args.result).read_text(encoding="utf-8"))
        if not isinstance(doc, dict) or not isinstance(doc.get("series"), list):
            raise ValueError("not a result document (no 'series' list)")
    except FileNotFoundError:
        print(f"{args.result}: no such file", file=sys.stderr)
        return EXIT_INVALID
    except (OSError, ValueError) as exc:
        print(f"{args.result}: {exc}", file=sys.stderr)
        return EXIT_INVALID
    try:
        written = plot_document(
            doc, args.output, tuple(args.format), args.width, args.height, args.series or None
        )
    except (KeyError, TypeError, ValueError) as exc:
        print(f"{args.result}: cannot plot: {type(exc).__name__}: {exc}", file=sys.stderr)
        return EXIT_INVALID
    print(f"wrote {len(written)} figure(s) to {args.output}", file=sys.stderr)
    return EXIT_OK


#: first pause between status polls [s]; it grows by POLL_GROWTH up to --poll
FIRST_POLL_S = 0.05
POLL_GROWTH = 1.5
#: pause after a failed poll [s], doubled on each further failure up to RETRY_MAX_S
RETRY_FIRST_S = 0.5
RETRY_MAX_S = 10.0


def _poll(client: Any, job_id: str, deadline: float) -> dict[str, Any] | None:
    """``GET /v1/jobs/{id}``, retried with exponential backoff on a transport error or a
    5xx answer (a restarting server, a database that is briefly down) until ``deadline``
    (monotonic seconds); ``None`` once the deadline has passed."""
    import httpx

    pause = RETRY_FIRST_S
    while True:
        try:
            r = client.get(f"/v1/jobs/{job_id}")
            if r.status_code < 500:
                r.raise_for_status()
                return r.json()
            problem = f"HTTP {r.status_code}"
        except httpx.TransportError as exc:
            problem = f"{type(exc).__name__}: {exc}"
        if time.monotonic() + pause > deadline:
            print(f"poll failed ({problem}); no time left to retry", file=sys.stderr)
            return None
        print(f"poll failed ({problem}); retrying in {pause:.1f} s", file=sys.stderr, flush=True)
        time.sleep(pause)
        pause = min(2 * pause, RETRY_MAX_S)


def _wait(client: Any, url: str, job: dict[str, Any], args: argparse.Namespace) -> int:
    """Poll the job until it ends, showing its progress; write the result with ``-o``.

    Polls start ``FIRST_POLL_S`` apart and slow down to ``--poll``, so a job of a fraction
    of a second is seen done a fraction of a second after it is."""
    job_id = job["id"]
    print(
        f"waiting for job {job_id} at {url} ({job['status']}; status every "
        f"{FIRST_POLL_S:g} to {args.poll:g} s, at most {args.timeout:g} s)",
        file=sys.stderr,
        flush=True,
    )
    last = None
    deadline = time.monotonic() + args.timeout
    pause = min(FIRST_POLL_S, args.poll)
    while job["status"] in ("queued", "running"):
        if time.monotonic() > deadline:
            print(f"error: job {job_id} still {job['status']} after {args.timeout:g} s",
                  file=sys.stderr)  # fmt: skip
            return EXIT_FAILURE
        time.sleep(pause)
        pause = min(pause * POLL_GROWTH, args.poll)
        polled = _poll(client, job_id, deadline)
        if polled is None:
            print(f"error: job {job_id}: the server did not answer", file=sys.stderr)
            return EXIT_FAILURE
        job = polled
        shown = (job["status"], job.get("progress_message"))
        if shown != last:
            last = shown
            print(
                f"{job['status']:9s} [{100 * (job.get('progress') or 0):5.1f} %] "
                f"{job.get('progress_message') or ''}",
                file=sys.stderr,
                flush=True,
            )
    if last is None:  # ended before the first poll (a reused result, a quick job)
        print(
            f"{job['status']:9s} [{100 * (job.get('progress') or 0):5.1f} %] "
            f"{job.get('progress_message') or ''}",
            file=sys.stderr,
            flush=True,
        )
    if job["status"] != "succeeded":
        reason = (job.get("error") or {}).get("reason", "")
        print(f"job {job_id} {job['status']}: {reason}", file=sys.stderr)
        return EXIT_FAILURE
    if args.output:
        doc = client.get(f"/v1/jobs/{job_id}/result").json()
        Path(args.output).write_text(json.dumps(doc), encoding="utf-8")
        print(f"wrote {args.output}", file=sys.stderr)
    return EXIT_OK


def cmd_assess(args: argparse.Namespace) -> int:
    from app.assess import main as assess_main

    return assess_main(args.rest)


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("railvib")
    except PackageNotFoundError:
        return "unknown (not installed)"


class _VersionAction(argparse.Action):
    """``--version``: the installed version, read only when asked (importlib.metadata
    scans the installed distributions: start-up time, issue 11)."""

    def __init__(self, option_strings: list[str], dest: str = argparse.SUPPRESS, **kw: Any):
        super().__init__(option_strings, dest, nargs=0, help="show the version and exit")

    def __call__(self, parser: Any, namespace: Any, values: Any, option: Any = None) -> None:
        sys.stdout.write(f"railvib {_version()}\n")  # as argparse's version action
        parser.exit()


EPILOG = """examples:
  railvib validate scenario.json
  railvib run scenario.json -o result.json
  railvib serve                          # API + worker on 127.0.0.1:8000 (foreground)
  railvib submit scenario.json --wait -o result.json
  railvib assess floor.csv --quantity acceleration

exit status: 0 success, 2 invalid input (each error as 'field path: message' on stderr),
1 any other failure. Settings come from RAILVIB_* environment variables (README)."""


def _sub(sub: Any, name: str, help: str, epilog: str) -> argparse.ArgumentParser:
    return sub.add_parser(
        name,
        help=help,
        description=help[0].upper() + help[1:] + ".",
        epilog=epilog,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="railvib",
        description="Railway-induced vibration: wheel/rail contact force and the vibration "
        "of track, slab and ground (CONTRACT.md §4).",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--version", action=_VersionAction)
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")
    _add_compute_commands(sub)
    _add_service_commands(sub)
    _add_client_commands(sub)
    from app.cli_service import add_commands

    add_commands(sub)  # keys, batch, beat (issue 16)
    return p


def _add_compute_commands(sub) -> None:
    """``run`` and ``validate``: in-process, no service."""
    s = _sub(sub, "run", "compute a scenario in-process and write the result document",
             "example:\n  railvib run scenario.json -o result.json")  # fmt: skip
    s.add_argument("scenario", help="scenario document (JSON, CONTRACT §2)")
    s.add_argument("-o", "--output", help="result document to write (default: stdout)")
    s.add_argument("-q", "--quiet", action="store_true", help="no progress on stderr")
    s.set_defaults(func=cmd_run)

    s = _sub(sub, "validate", "validate a scenario without computing it",
             "example:\n  railvib validate scenario.json  # exit 2 lists bad fields")  # fmt: skip
    s.add_argument("scenario", help="scenario document (JSON, CONTRACT §2)")
    s.set_defaults(func=cmd_validate)


def _add_service_commands(sub) -> None:
    """``serve``, ``worker`` and ``migrate``: the service's processes and its database."""
    s = _sub(sub, "serve", "run the API and a worker (embedded default: no external services)",
             "stays in the foreground until Ctrl-C or SIGTERM.\nexample:\n"
             "  RAILVIB_PORT=8080 railvib serve")  # fmt: skip
    s.add_argument("--host", default=os.environ.get("RAILVIB_HOST", "127.0.0.1"),
                   help="address to listen on (default: $RAILVIB_HOST or 127.0.0.1)")  # fmt: skip
    s.add_argument("--port", type=int, default=int(os.environ.get("RAILVIB_PORT", "8000")),
                   help="port to listen on (default: $RAILVIB_PORT or 8000)")  # fmt: skip
    s.add_argument("--no-worker", action="store_true", help="API only (workers run elsewhere)")
    s.add_argument("--no-beat", action="store_true", help="no beat (it runs elsewhere)")
    s.add_argument("--api-workers", type=int,
                   default=int(os.environ.get("RAILVIB_API_WORKERS", "1")),
                   help="API processes (uvicorn --workers; default: $RAILVIB_API_WORKERS or 1); "
                   "each has its own rate limiter, so a tenant's rate is per process")  # fmt: skip
    s.set_defaults(func=cmd_serve)

    s = _sub(sub, "worker", "run a Celery worker for the configured broker and database",
             "example:\n  RAILVIB_BROKER_URL=redis://127.0.0.1:6379/0 railvib worker")  # fmt: skip
    s.set_defaults(func=cmd_worker)

    s = _sub(sub, "migrate", "create or upgrade the database schema",
             "example:\n  RAILVIB_DATABASE_URL=postgresql://... railvib migrate")  # fmt: skip
    s.set_defaults(func=cmd_migrate)


def _add_client_commands(sub) -> None:
    """``submit`` (to a server), ``plot`` and ``assess`` (of documents and signals)."""
    s = _sub(sub, "submit", "submit a scenario to a railvib server",
             "prints the job id on stdout; with --wait, progress on stderr.\nexamples:\n"
             "  railvib submit scenario.json\n"
             "  railvib submit scenario.json --wait -o result.json\n"
             "  RAILVIB_PORT=8080 railvib submit scenario.json --wait")  # fmt: skip
    s.add_argument("scenario", help="scenario document (JSON, CONTRACT §2)")
    s.add_argument("--url", default=None,
                   help="server address (default: http://$RAILVIB_HOST:$RAILVIB_PORT, "
                   "127.0.0.1 and 8000 when unset)")  # fmt: skip
    s.add_argument("--key", help="API key sent as X-API-Key (default: $RAILVIB_API_KEY)")
    s.add_argument("--wait", action="store_true",
                   help="wait for the job to end, showing its progress; failed polls are "
                   "retried with backoff")  # fmt: skip
    s.add_argument("-o", "--output", help="with --wait: write the result document here")
    s.add_argument("--timeout", type=float, default=3600.0,
                   help="with --wait: seconds to wait at most (default 3600)")  # fmt: skip
    s.add_argument("--poll", type=float, default=0.5,
                   help=f"with --wait: longest pause between status polls [s] (default 0.5; "
                   f"polls start {FIRST_POLL_S:g} s apart)")  # fmt: skip
    s.set_defaults(func=cmd_submit)

    s = _sub(sub, "plot", "figures of a result document (every series, a summary)",
             "examples:\n  railvib plot result.json -o figures\n"
             "  railvib plot result.json -o figures --format png svg --series summary")  # fmt: skip
    s.add_argument("result", help="result document (JSON)")
    s.add_argument("-o", "--output", required=True, help="directory for the figures")
    s.add_argument("--format", nargs="+", choices=["png", "svg"], default=["png"],
                   help="image formats (default png)")  # fmt: skip
    s.add_argument("--width", type=int, default=900, help="px (100 to 4000)")
    s.add_argument("--height", type=int, default=600, help="px (100 to 4000)")
    s.add_argument("--series", nargs="*", help="only these series ('summary': the page)")
    s.set_defaults(func=cmd_plot)

    s = sub.add_parser(
        "assess",
        help="vibration metrics of a measured signal (railvib assess --help)",
        add_help=False,
    )
    s.add_argument("rest", nargs=argparse.REMAINDER, help="the arguments of railvib assess")
    s.set_defaults(func=cmd_assess)


def main(argv: list[str] | None = None) -> int:
    from app.blas_threads import default_to_one

    default_to_one()  # before anything loads numpy (app.blas_threads: measured)
    argv = sys.argv[1:] if argv is None else argv
    if argv and argv[0] == "assess":  # its own parser, options in any order
        from app.assess import main as assess_main

        return assess_main(argv[1:])
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except KeyboardInterrupt:
        return EXIT_FAILURE


def program() -> NoReturn:
    """The ``railvib`` program (its console script, ``python -m app.cli``): :func:`main`,
    its status as the exit status. The heap is frozen first (``gc.freeze``): the
    interpreter's finalisation then leaves the objects of the program's life to the
    operating system instead of collecting them, which cost a stopping ``serve`` 0.46 s
    of CPU (a heap of the API's imports; 0.04 s frozen), and its worker and beat ~0.3 s
    each. Nothing of the program's own work is left: the commands close their files and
    sessions before they return, and ``atexit`` handlers (logging's flush among them)
    run as before. Not in :func:`main`, which tests call in their own process."""
    _OWN_PROCESS[0] = True
    try:
        status = main()
    finally:
        gc.freeze()
    sys.exit(status)


if __name__ == "__main__":
    program()
