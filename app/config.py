"""Service settings in one typed object, read from ``RAILVIB_*`` environment variables."""

from __future__ import annotations

import os
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

from pydantic import BaseModel, ConfigDict, Field
from pydantic_settings import BaseSettings, SettingsConfigDict


class TenantLimits(BaseModel):
    """Per-tenant limits (issue 16); ``Settings.tenant_limits`` overrides them per tenant."""

    model_config = ConfigDict(extra="forbid")

    max_queued_jobs: int = Field(default=2000, ge=1, description="queued + running jobs")
    rate_per_s: float = Field(default=20.0, gt=0, description="requests per second, sustained")
    rate_burst: int = Field(default=100, ge=1, description="requests in a burst")
    max_body_bytes: int = Field(default=5 * 1024 * 1024, ge=1024)
    max_frequencies: int = Field(default=200_000, ge=1, description="narrow-band lines")
    max_time_steps: int = Field(default=1_000_000, ge=1, description="time-domain steps")
    max_batch_members: int = Field(default=5000, ge=1)


@dataclass(frozen=True)
class DbOptions:
    """The database timeouts and pool sizes of one engine (``app.db.engine_for``)."""

    timeout_s: float = 1.5
    connect_timeout_s: int = 2
    pool_size: int = 10
    max_overflow: int = 20
    pool_timeout_s: float = 1.0
    retry_s: float = 1.0


class Settings(BaseSettings):
    """Settings of the API, the worker and the command line.

    The embedded default needs no external service: SQLite under ``data_dir`` and kombu's
    filesystem transport under ``data_dir/queue``. Production sets ``database_url``
    (PostgreSQL) and ``broker_url`` (Redis).
    """

    model_config = SettingsConfigDict(env_prefix="RAILVIB_", extra="ignore")

    data_dir: Path = Field(default=Path("data"), description="SQLite file and embedded queue")
    database_url: str | None = Field(default=None, description="SQLAlchemy URL; default SQLite")
    broker_url: str = Field(default="filesystem://", description="Celery broker URL")
    host: str = "127.0.0.1"
    port: int = 8000
    max_body_bytes: int = Field(default=5 * 1024 * 1024, ge=1024)
    max_attempts: int = Field(default=3, ge=1, le=20)
    job_time_limit_s: int = Field(default=1800, ge=10, description="hard limit per attempt")
    visibility_timeout_s: int = Field(default=3600, ge=60)
    sweep_interval_s: float = Field(default=10.0, gt=0)
    queued_stale_s: float = Field(default=30.0, gt=0, description="re-send queued jobs after")
    heartbeat_s: float = Field(default=5.0, gt=0, description="a running job's heartbeat")
    worker_heartbeat_s: float | None = Field(
        default=None,
        gt=0,
        description="a worker's own heartbeat, which /health reads (default heartbeat_s)",
    )
    running_stale_s: float = Field(default=60.0, gt=0, description="re-send running jobs after")
    worker_concurrency: int = Field(default=1, ge=1, le=64)
    worker_nice: int = Field(
        default=10,
        ge=0,
        le=19,
        description="niceness added to worker processes: the API on the same cores stays "
        "responsive while they compute (issue 13); 0 keeps the worker's priority",
    )
    db_timeout_s: float = Field(
        default=1.5, gt=0, le=600, description="bound of one wait on the database server"
    )
    db_connect_timeout_s: int = Field(default=2, ge=2, le=60, description="libpq minimum: 2")
    db_pool_size: int = Field(
        default=10,
        ge=1,
        le=200,
        description="database connections kept open per process; also the API's number of "
        "request threads, so that no request opens a connection of its own",
    )
    db_max_overflow: int = Field(default=20, ge=0, le=200)
    db_pool_timeout_s: float = Field(default=1.0, gt=0, le=60)
    db_retry_s: float = Field(
        default=1.0, gt=0, le=60, description="probe period of a database found down"
    )
    broker_timeout_s: float = Field(
        default=1.0, gt=0, le=60, description="bound of one publish or check on the broker"
    )
    broker_retry_s: float | None = Field(
        default=None,
        gt=0,
        le=600,
        description="after a failed publish, publishing is skipped for so long (the sweep "
        "sends those jobs later; default 5 broker_timeout_s)",
    )
    restart_backoff_s: float = Field(
        default=1.0,
        gt=0,
        le=30,
        description="railvib serve restarts a worker (or beat) that died after so long, "
        "doubling to 30 s while it keeps dying",
    )
    drain_timeout_s: float = Field(
        default=30.0, ge=0, description="SIGTERM: wait so long for running jobs, then requeue"
    )
    queue_backend: str = Field(
        default="worker.queue:CeleryQueue",
        description="the app.queue.JobQueue implementation, as module:Class",
    )
    # tenants, limits, beat (issue 16)
    api_keys: str = Field(default="", description="'tenant:key,...'; empty: keyless", repr=False)
    limits: TenantLimits = Field(default_factory=TenantLimits, description="every tenant's")
    tenant_limits: dict[str, dict[str, float]] = Field(
        default_factory=dict, description='per-tenant overrides, {"tenant": {"rate_per_s": 5}}'
    )
    retry_after_s: int = Field(default=30, ge=1, description="Retry-After of a 429")
    plot_workers: int = Field(
        default_factory=lambda: min(2, os.cpu_count() or 1),
        ge=0,
        le=16,
        description="processes drawing PNG/SVG figures (issue 14); 0: in the API's threads",
    )
    api_key_cache_s: float = Field(
        default=5.0,
        ge=0,
        le=300,
        description="an API key's tenant is cached so long (a revoke takes effect within "
        "it); 0: looked up on every request",
    )
    beat_reload_s: float = Field(default=5.0, gt=0, description="beat re-reads schedules")
    beat_backend: str = Field(
        default="worker.beat:run_beat", description="runs Celery beat, as module:function"
    )

    def model_post_init(self, _context: object) -> None:
        if self.job_time_limit_s >= self.visibility_timeout_s:
            raise ValueError("job_time_limit_s must be below visibility_timeout_s")
        if self.running_stale_s <= 2 * max(self.heartbeat_s, self.consumer_heartbeat_s):
            raise ValueError("running_stale_s must exceed twice heartbeat_s and worker_heartbeat_s")
        for tenant in self.tenant_limits:
            self.limits_for(tenant)  # a bad override fails at start, not in a request

    @property
    def broker_down_s(self) -> float:
        """Seconds for which a publish that failed makes the queue skip publishing
        (``worker.queue.CeleryQueue``): ``broker_retry_s``, else 5 ``broker_timeout_s``."""
        return self.broker_retry_s or 5 * self.broker_timeout_s

    @property
    def consumer_heartbeat_s(self) -> float:
        """Seconds between two heartbeats of a worker itself (``worker.consumer``):
        ``worker_heartbeat_s``, else ``heartbeat_s`` as for its jobs."""
        return self.worker_heartbeat_s or self.heartbeat_s

    def limits_for(self, tenant: str) -> TenantLimits:
        override = self.tenant_limits.get(tenant)
        if not override:
            return self.limits
        return TenantLimits.model_validate(self.limits.model_dump() | override)

    @property
    def sqlalchemy_url(self) -> str:
        if self.database_url:
            url = self.database_url
            if url.startswith("postgresql://"):
                url = "postgresql+psycopg://" + url[len("postgresql://") :]
            return url
        return f"sqlite:///{(self.data_dir / 'railvib.db').resolve()}"

    @property
    def db_options(self) -> DbOptions:
        return DbOptions(
            timeout_s=self.db_timeout_s,
            connect_timeout_s=self.db_connect_timeout_s,
            pool_size=self.db_pool_size,
            max_overflow=self.db_max_overflow,
            pool_timeout_s=self.db_pool_timeout_s,
            retry_s=self.db_retry_s,
        )

    @property
    def queue_dir(self) -> Path:
        return (self.data_dir / "queue").resolve()


@lru_cache(maxsize=1)
def get_settings() -> Settings:
    return Settings()
