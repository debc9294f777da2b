"""Schema-driven fuzzing of the whole API with schemathesis (issue 13, item 13): every
operation, at least 200 generated requests each, answers no 5xx and nothing that breaks
its own OpenAPI document (status codes, content types, bodies); some generated scenarios
are accepted (202), from the shared scenarios given as request examples.

Marked ``fuzz``. The default run keeps it short (25 examples per operation);
``RAILVIB_FUZZ_EXAMPLES=200 pytest -m fuzz`` is the full run of the issue."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import pytest
import schemathesis
from hypothesis import HealthCheck, settings
from schemathesis.specs.openapi.checks import positive_data_acceptance

from app.api import create_app
from app.config import Settings, TenantLimits
from app.db import migrate, session_scope, utcnow
from app.workers import beat
from tests.faults import MemoryQueue

# the plugin that turns ``@schema.parametrize()`` into test items: pyproject.toml keeps its
# entry point out of the other pytest processes (``-p no:schemathesis``); a test module's
# ``pytest_plugins`` is registered after its import and before its collection
pytest_plugins = ["schemathesis.pytest.plugin"]

# one xdist worker runs the whole module: the last test reads what the others collected
pytestmark = [pytest.mark.fuzz, pytest.mark.xdist_group("fuzz")]
EXAMPLES = int(os.environ.get("RAILVIB_FUZZ_EXAMPLES", "25"))

# a database of its own: the worker registered below must not make /health of the other
# test modules (which share the session's data directory) report a live worker
_SETTINGS = Settings(
    running_stale_s=86400.0,
    data_dir=Path(tempfile.mkdtemp(prefix="railvib-fuzz-")),
    limits=TenantLimits(rate_per_s=1e6, rate_burst=10**6),
)
_app = create_app(_SETTINGS, sweep=False, queue=MemoryQueue())
schema = schemathesis.openapi.from_asgi("/openapi.json", _app)
if EXAMPLES < 200:  # the short run: explicit examples and random generation only
    schema.config.phases.update(phases=["examples", "fuzzing"])
ACCEPTED: list[str] = []


@pytest.fixture(scope="module", autouse=True)
def _database():
    """The database of the app, made when the module's first test runs: every xdist
    worker collects this module (importing it builds the schema), one runs it, and
    only that one migrates a database (Alembic's import and five migrations)."""
    migrate(_SETTINGS.sqlalchemy_url)
    with session_scope(_SETTINGS.sqlalchemy_url) as db:  # a worker is up: /health may be 200
        beat(db=db, token="fuzz-worker", hostname="fuzz", pid=1, started_at=utcnow())


@schema.parametrize()
@settings(max_examples=EXAMPLES, deadline=None, derandomize=True,
          suppress_health_check=list(HealthCheck))  # fmt: skip
def test_no_5xx_and_every_response_matches_the_document(case):
    # the cross-field rules of a scenario ("receivers need a ground") are not all in the
    # schema, so a schema-valid scenario may rightly get 422: that check is left out
    response = case.call_and_validate(excluded_checks=[positive_data_acceptance])
    if case.method == "POST" and response.status_code == 202:
        ACCEPTED.append(response.json()["id"])


def test_generated_scenarios_were_accepted():
    assert ACCEPTED, "no generated scenario was accepted"
