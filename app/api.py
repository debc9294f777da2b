"""The HTTP API (CONTRACT §5): the application factory.

Routes live in :mod:`app.routes` (one ``APIRouter`` per module, included below); errors
are problem+json (:mod:`app.problems`); response bodies are typed (:mod:`app.models`).
The queue is reached through the port :class:`app.queue.JobQueue` only.
"""

from __future__ import annotations

import json
import logging
import threading
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from pathlib import Path
from typing import Any

import anyio.to_thread
from fastapi import FastAPI
from fastapi.openapi.utils import get_openapi

from app.access import install_tenancy
from app.config import Settings, get_settings
from app.figures import FigurePool
from app.models import Problem
from app.observability import instrument
from app.problems import BodyLimit, CatchAll, install_handlers
from app.publisher import Publisher
from app.queue import JobQueue, load_queue
from app.routes import batches, health, jobs, metrics, results, schedules, web
from app.schema import scenario_json_schema
from app.sweep import SweepThread

log = logging.getLogger(__name__)

#: the shared scenarios (CONTRACT §2), shown as request examples where they are present
#: the shared scenarios as the package carries them (app/examples: byte-identical copies,
#: tests/test_results_formats.py), so that an installed service has them too
SHARED_SCENARIOS = Path(__file__).resolve().parent / "examples"


def create_app(
    settings: Settings | None = None,
    *,
    sweep: bool = True,
    queue: JobQueue | None = None,
    allow_keyless: bool | None = None,
) -> FastAPI:
    settings = settings or get_settings()
    queue = queue if queue is not None else load_queue(settings)

    @asynccontextmanager
    async def lifespan(_app: FastAPI) -> AsyncIterator[None]:
        # as many request threads as pooled connections: with anyio's default 40 threads
        # over a pool of 10, each request past the tenth opened and closed a connection
        # of its own (on PostgreSQL a server process each: load 17 on two cores with 50
        # clients, submit p95 1.2 s)
        anyio.to_thread.current_default_thread_limiter().total_tokens = settings.db_pool_size
        examples = [e["value"] for e in scenario_examples().values()]
        threading.Thread(target=jobs.warm_up, args=(examples,), daemon=True).start()
        thread = SweepThread(settings, queue) if sweep else None
        if thread is not None:
            thread.start()
        yield
        if thread is not None:
            thread.stopped.set()
        publisher.close(timeout=2 * settings.broker_timeout_s)
        app.state.figures.shutdown()

    app = FastAPI(
        title="railvib",
        version=__import__("solver").__version__,
        description="Railway-induced vibration: submit a scenario, get contact forces and "
        "the vibration of track, slab and ground.",
        lifespan=lifespan,
    )
    app.state.settings = settings
    app.state.queue = queue
    app.state.publisher = publisher = Publisher(queue)
    app.state.figures = FigurePool(settings.plot_workers)  # processes, started when needed
    install_handlers(app)

    app.include_router(jobs.router)
    app.include_router(health.router)
    app.include_router(results.router)
    app.include_router(batches.router)
    app.include_router(schedules.router)
    app.include_router(metrics.router)
    app.include_router(web.router)
    install_tenancy(app, settings, allow_keyless=allow_keyless)  # X-API-Key, limits
    instrument(app)

    app.openapi = lambda: _openapi(app)  # type: ignore[method-assign]
    app.add_middleware(BodyLimit, limit=settings.max_body_bytes)
    app.add_middleware(CatchAll)
    return app


def serve_app() -> FastAPI:
    """The app of one of ``railvib serve --api-workers N``'s API processes (a uvicorn
    factory): the settings of the environment, no sweep (the beat runs it), keyless only
    when ``RAILVIB_HOST`` is a loopback address."""
    from app.observability import configure_logging
    from app.tenants import is_loopback

    configure_logging()
    settings = get_settings()
    return create_app(settings, sweep=False, allow_keyless=is_loopback(settings.host))


def scenario_examples(folder: Path = SHARED_SCENARIOS) -> dict[str, Any]:
    """OpenAPI ``examples`` of the request body: each shared scenario by its file name."""
    out: dict[str, Any] = {}
    for path in sorted(folder.glob("*.json")):
        try:
            doc = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            continue
        out[path.stem] = {"summary": doc.get("name", path.stem), "value": doc}
    return out


def _openapi(app: FastAPI) -> dict[str, Any]:
    if app.openapi_schema:
        return app.openapi_schema
    schema = get_openapi(
        title=app.title, version=app.version, routes=app.routes, description=app.description
    )
    components = schema.setdefault("components", {}).setdefault("schemas", {})
    ref_template = "#/components/schemas/{model}"
    for name, model_schema in (
        ("Scenario", scenario_json_schema(ref_template)),
        ("Problem", Problem.model_json_schema(by_alias=True, ref_template=ref_template)),
    ):
        components.update(model_schema.pop("$defs", {}))
        components[name] = model_schema
    examples = scenario_examples()
    if examples:
        body = schema["paths"]["/v1/jobs"]["post"]["requestBody"]["content"]["application/json"]
        body["examples"] = examples
    app.openapi_schema = schema
    return schema
