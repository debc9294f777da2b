"""Jobs and their results in the database (keyword-only service functions).

Arrays are stored as compressed ``.npz`` bytes (values and axes in one blob), metadata
and the summary as JSON. Writing a job's result replaces its series in one transaction,
so a result written twice never leaves duplicate rows (the table has a unique
``(job_id, name)`` constraint too).
"""

from __future__ import annotations

import io
from datetime import datetime
from typing import TYPE_CHECKING, Any

from sqlalchemy import delete, func, literal, select, tuple_, update
from sqlalchemy.orm import Session

from app.db import Job, SeriesRow, utcnow

if TYPE_CHECKING:  # numpy is imported where arrays are packed or unpacked: railvib beat
    # (the sweep) reads rows only and so does without it (~0.1 s of CPU at each start)
    import numpy as np


class JobNotFound(LookupError):
    pass


class SeriesNotFound(LookupError):
    pass


def pack_arrays(values: np.ndarray, axes: list[np.ndarray]) -> bytes:
    import numpy as np

    buf = io.BytesIO()
    arrays = {"values": values} | {f"axis{i}": a for i, a in enumerate(axes)}
    np.savez_compressed(buf, allow_pickle=False, **arrays)
    return buf.getvalue()


def unpack_arrays(data: bytes) -> tuple[np.ndarray, list[np.ndarray]]:
    import numpy as np

    with np.load(io.BytesIO(data), allow_pickle=False) as z:
        values = z["values"]
        axes = [z[f"axis{i}"] for i in range(len(z.files) - 1)]
    return values, axes


def create_job(*, db: Session, scenario_si: dict[str, Any]) -> Job:
    job = Job(name=scenario_si["name"], status="queued", scenario=scenario_si, attempts=0)
    job.progress = 0.0
    db.add(job)
    db.flush()
    return job


def get_job(*, db: Session, job_id: str, for_update: bool = False) -> Job:
    stmt = select(Job).where(Job.id == job_id)
    if for_update:
        stmt = stmt.with_for_update()
    job = db.scalars(stmt).first()
    if job is None:
        raise JobNotFound(job_id)
    return job


#: a job row's columns but the scenario document (a status poll does not show it)
STATUS_COLUMNS = tuple(c for c in Job.__table__.c if c.key != "scenario")


def job_status(*, db: Session, job_id: str) -> Any:
    """The job's row without its scenario, as a plain row (attributes named as
    :class:`Job`'s), or None: a Core statement, not an ORM load (issue 13: a status
    poll's read cost 0.8 ms of CPU as an ORM object)."""
    stmt = select(*STATUS_COLUMNS).where(Job.__table__.c.id == job_id)
    return db.connection().execute(stmt).first()


#: the listing counts its matching jobs up to this many; past it ``total`` is a lower bound
COUNT_CAP = 10_000


def list_jobs(
    *,
    db: Session,
    offset: int = 0,
    limit: int = 50,
    status: str | None = None,
    after: str | None = None,
    tenant: str | None = None,
    count_cap: int = COUNT_CAP,
) -> tuple[list[Any], int, bool]:
    """Jobs newest first (``created_at``, then ``id``, both descending), their count and
    whether that count is a lower bound. The jobs are rows of :data:`STATUS_COLUMNS`
    (attributes named as :class:`Job`'s), not ORM objects.

    ``after`` (a job id) is a keyset cursor: the jobs that follow it in that order, read
    through the ``(created_at, id)`` indexes instead of counting past an offset. The
    scenario documents are not loaded (the listing does not show them).

    The count stops at ``count_cap`` matching jobs: exact below it, else ``count_cap``
    and True ("at least"). An exact count reads every matching index entry (10^5 jobs:
    0.2-0.5 s on PostgreSQL under load, issue 13), a capped one at most ``count_cap``."""
    stmt = select(*STATUS_COLUMNS)
    matching = select(literal(1)).select_from(Job)  # an index alone can answer it
    if status:
        stmt = stmt.where(Job.status == status)
        matching = matching.where(Job.status == status)
    if tenant is not None:  # a tenant sees only its own jobs (issue 16)
        stmt = stmt.where(Job.tenant == tenant)
        matching = matching.where(Job.tenant == tenant)
    if after is not None:
        mine = [Job.tenant == tenant] if tenant is not None else []
        cursor = db.execute(select(Job.created_at, Job.id).where(Job.id == after, *mine)).first()
        if cursor is None:
            raise JobNotFound(after)
        stmt = stmt.where(tuple_(Job.created_at, Job.id) < tuple_(*cursor))
    order = (Job.created_at.desc(), Job.id.desc())
    jobs = list(db.connection().execute(stmt.order_by(*order).offset(offset).limit(limit)))
    capped = matching.limit(count_cap + 1).subquery()
    total = int(db.scalar(select(func.count()).select_from(capped)) or 0)
    return jobs, min(total, count_cap), total > count_cap


def write_result(
    *,
    db: Session,
    job: Job,
    summary: dict[str, Any],
    series: list[tuple[dict[str, Any], np.ndarray, list[np.ndarray]]],
    solver_version: str,
    solver_seconds: float,
    warnings: list[str] | None = None,
) -> None:
    """Replace the job's series and mark it succeeded (inside the caller's transaction)."""
    db.execute(delete(SeriesRow).where(SeriesRow.job_id == job.id))
    for position, (meta, values, axes) in enumerate(series):
        db.add(
            SeriesRow(
                job_id=job.id,
                position=position,
                name=meta["name"],
                meta=meta,
                data=pack_arrays(values, axes),
            )
        )
    job.summary = summary
    job.warnings = list(warnings or [])
    job.status = "succeeded"
    job.progress = 1.0
    job.progress_message = "done"
    job.error = None
    job.solver_version = solver_version
    job.solver_seconds = solver_seconds
    now = utcnow()
    job.finished_at = now
    job.updated_at = now


def record_result(
    *,
    db: Session,
    job_id: str,
    attempt: int,
    claim_token: str,
    summary: dict[str, Any],
    series: list[tuple[dict[str, Any], np.ndarray, list[np.ndarray]]],
    solver_version: str,
    solver_seconds: float,
    warnings: list[str] | None = None,
) -> bool:
    """Mark the job succeeded and store its series, only if attempt ``attempt`` under
    ``claim_token`` still runs it (compare-and-set on the row, inside the caller's
    transaction): False, and nothing written, when it was cancelled, deleted or taken
    over meanwhile. A cancel racing this write either wins (no result) or loses (409)."""
    now = utcnow()
    res = db.execute(
        update(Job)
        .where(
            Job.id == job_id,
            Job.status == "running",
            Job.attempts == attempt,
            Job.claim_token == claim_token,
        )
        .values(
            status="succeeded",
            summary=summary,
            warnings=list(warnings or []),
            progress=1.0,
            progress_message="done",
            error=None,
            solver_version=solver_version,
            solver_seconds=solver_seconds,
            finished_at=now,
            updated_at=now,
        )
    )
    if res.rowcount != 1:
        return False
    db.execute(delete(SeriesRow).where(SeriesRow.job_id == job_id))
    for position, (meta, values, axes) in enumerate(series):
        db.add(SeriesRow(job_id=job_id, position=position, name=meta["name"], meta=meta,
                         data=pack_arrays(values, axes)))  # fmt: skip
    return True


def cancel_job(*, db: Session, job_id: str) -> bool:
    """Cancel a queued or running job (compare-and-set); False when it was not."""
    now = utcnow()
    res = db.execute(
        update(Job)
        .where(Job.id == job_id, Job.status.in_(("queued", "running")))
        .values(status="cancelled", finished_at=now, updated_at=now)
    )
    return res.rowcount == 1


def delete_finished_job(*, db: Session, job_id: str) -> bool:
    """Delete a finished job and its series; False when it is not finished (any more)."""
    res = db.execute(
        delete(Job).where(Job.id == job_id, Job.status.in_(("succeeded", "failed", "cancelled")))
    )
    if res.rowcount != 1:
        return False
    db.execute(delete(SeriesRow).where(SeriesRow.job_id == job_id))
    return True


def series_names(*, db: Session, job_id: str) -> list[str]:
    rows = db.scalars(
        select(SeriesRow.name).where(SeriesRow.job_id == job_id).order_by(SeriesRow.position)
    )
    return list(rows)


def load_series(
    *, db: Session, job_id: str, name: str | None = None
) -> list[tuple[dict[str, Any], np.ndarray, list[np.ndarray]]]:
    stmt = select(SeriesRow).where(SeriesRow.job_id == job_id).order_by(SeriesRow.position)
    if name is not None:
        stmt = stmt.where(SeriesRow.name == name)
    out = []
    for row in db.scalars(stmt):
        values, axes = unpack_arrays(row.data)
        out.append((row.meta, values, axes))
    if name is not None and not out:
        raise SeriesNotFound(name)
    return out


def delete_job(*, db: Session, job: Job) -> None:
    db.execute(delete(SeriesRow).where(SeriesRow.job_id == job.id))
    db.delete(job)


def stale_jobs(
    *, db: Session, queued_before: datetime, heartbeat_before: datetime, limit: int = 100
) -> list[Job]:
    """Jobs queued but not picked up since ``queued_before``, or running without a
    heartbeat since ``heartbeat_before`` (their worker died)."""
    queued = select(Job).where(
        Job.status == "queued",
        func.coalesce(Job.enqueued_at, Job.created_at) < queued_before,
        Job.reused_from.is_(None),  # waits for an identical job (app.reuse), not for a worker
    )
    running = select(Job).where(
        Job.status == "running",
        func.coalesce(Job.heartbeat_at, Job.started_at) < heartbeat_before,
    )
    jobs = list(db.scalars(queued.limit(limit))) + list(db.scalars(running.limit(limit)))
    return jobs
