"""The REST API under /api/v1 (OpenAPI at /openapi.json) and the dashboard at /.

Every answer is the library's report as plain data, the same JSON the CLI's ``--json`` prints.
Nothing here writes: the coreset endpoint chooses without keeping the choice, and the SQL
endpoint is calibra.serve.readonly_sql's.
"""

from contextlib import asynccontextmanager
from pathlib import Path
from typing import Annotated

import anyio
from fastapi import FastAPI, HTTPException, Query, Request
from fastapi.responses import HTMLResponse, JSONResponse
from pydantic import BaseModel, Field
from starlette.middleware.trustedhost import TrustedHostMiddleware

from calibra import __version__
from calibra.engine import workspace as ws
from calibra.errors import CalibraError, UnknownDataset
from calibra.reports import references
from calibra.reports.audit import check_policy
from calibra.reports.jsonable import to_json
from calibra.reports.profile import check_control_mode
from calibra.reports.query import fetch_rows
from calibra.serve import readonly_sql
from calibra.serve.workspace_view import WorkspaceView

MAX_BODY_BYTES = 64 * 1024
SQL_CONCURRENCY = 4  # SQL queries (worker processes) at once
SQL_QUEUE = 64  # SQL requests waiting for one of them; beyond, 429
DASHBOARD = Path(__file__).with_name("dashboard.html")
TRACE_POINTS = 600
PAGE = 1000


class StrictJSON(JSONResponse):
    """JSON with NaN and infinities as null, as browsers' JSON.parse requires."""

    def render(self, content) -> bytes:
        return to_json(content, indent=None).encode()


class SqlRequest(BaseModel):
    sql: str = Field(..., max_length=readonly_sql.MAX_SQL_CHARS, examples=["SELECT count(*) FROM episodes"])
    dataset: str | None = Field(None, description="a dataset's name from /api/v1/datasets; none for a query "
                                                  "that reads no table")
    max_rows: int = Field(1000, ge=1, le=readonly_sql.MAX_ROWS)


def create_app(home: Path, sql_time_limit_s: float = readonly_sql.TIME_LIMIT_S,
               allowed_hosts: list[str] | None = None) -> FastAPI:
    """The app serving the workspace at ``home``; a SQL query is stopped after ``sql_time_limit_s``.
    ``allowed_hosts``: the Host headers answered (a page on another site that rebinds its DNS name to
    127.0.0.1 sends its own name, and is refused); None answers any."""
    view = WorkspaceView(home)
    sql_limiter = anyio.CapacityLimiter(SQL_CONCURRENCY)

    @asynccontextmanager
    async def lifespan(_):
        yield
        view.close()  # the datasets' connections

    app = FastAPI(title="Calibra", version=__version__, default_response_class=StrictJSON, lifespan=lifespan,
                  description="Dataset observability for robot imitation learning: the workspace's datasets, "
                              "their audits, certificates, metrics and a read-only SQL endpoint.")
    app.state.view = view
    if allowed_hosts is not None:
        app.add_middleware(TrustedHostMiddleware, allowed_hosts=allowed_hosts)

    @app.middleware("http")
    async def bounded_body(request: Request, call_next):
        size = request.headers.get("content-length")
        if size is not None and (not size.isdigit() or int(size) > MAX_BODY_BYTES):
            return StrictJSON({"error": f"the request body is over {MAX_BODY_BYTES // 1024} KB"}, status_code=413)
        if size is None and request.method in ("POST", "PUT", "PATCH"):
            return StrictJSON({"error": "send the body with a Content-Length"}, status_code=411)
        return await call_next(request)

    @app.exception_handler(UnknownDataset)
    async def unknown(_, exc: UnknownDataset):
        return StrictJSON({"error": str(exc)}, status_code=404)

    @app.exception_handler(CalibraError)
    async def bad_request(_, exc: CalibraError):
        return StrictJSON({"error": str(exc)}, status_code=400)

    def report(name: str, kind: str, compute, **params):
        return view.cached(name, (kind, tuple(sorted(params.items()))), compute)

    @app.get("/", response_class=HTMLResponse, include_in_schema=False)
    def dashboard() -> HTMLResponse:
        return HTMLResponse(DASHBOARD.read_text(encoding="utf-8"))

    @app.get("/api/v1/datasets", summary="Every landed dataset with its score and verdict")
    def datasets() -> list[dict]:
        out = []
        for name in view.names():
            info = view.opened(name).info
            score = report(name, "score", lambda ds: ds.score())
            certificate = report(name, "certify", lambda ds: ds.certify())
            out.append({"name": name, "source": info["source"], "format": info["format"],
                        "n_episodes": info["n_episodes"], "n_frames": info["n_frames"], "fps": info.get("fps"),
                        "score": score["score"], "category": score["category"], "verdict": certificate["verdict"],
                        "failures": len(certificate["failures"]), "warnings": len(certificate["warnings"])})
        return out

    @app.get("/api/v1/datasets/{name}", summary="dataset.json: source, format, fps, features, keys")
    def dataset(name: str) -> dict:
        info = view.opened(name).info
        return {"name": name, **{k: info.get(k) for k in ("source", "format", "format_version", "fps", "n_episodes",
                                                          "n_frames", "robot", "action_key", "state_key",
                                                          "action_dim", "state_dim", "features", "macro_versions")}}

    @app.get("/api/v1/datasets/{name}/audit", summary="The audit (calibra audit --json)")
    def audit(name: str, policy: str | None = None) -> dict:
        check_policy(policy)
        return report(name, "audit", lambda ds: ds.audit(policy=policy), policy=policy)

    @app.get("/api/v1/datasets/{name}/score", summary="The 0-100 score (calibra score --json)")
    def score(name: str, reference: str | None = None, control_mode: str | None = None) -> dict:
        check_control_mode(control_mode)
        return report(name, "score", lambda ds: ds.score(reference, control_mode), reference=reference,
                      control_mode=control_mode)

    @app.get("/api/v1/datasets/{name}/certify", summary="The certificate (calibra certify --json)")
    def certify(name: str, reference: str | None = None, policy: str | None = None,
                control_mode: str | None = None, strict: bool = False) -> dict:
        check_policy(policy)
        check_control_mode(control_mode)
        return report(name, "certify", lambda ds: ds.certify(reference, policy, control_mode, strict),
                      reference=reference, policy=policy, control_mode=control_mode, strict=strict)

    @app.get("/api/v1/datasets/{name}/compare", summary="Against a reference profile (calibra compare --json)")
    def compare(name: str, reference: str) -> dict:
        return report(name, "compare", lambda ds: ds.compare(reference), reference=reference)

    @app.get("/api/v1/datasets/{name}/coreset", summary="The coreset calibra prune would keep (nothing is written)")
    def coreset(name: str, keep: Annotated[float, Query(gt=0, le=1)] = 0.3, strategy: str = "diversity") -> dict:
        from calibra.coreset.prune import choose

        return report(name, "coreset", lambda ds: choose(ds._cat, keep=keep, strategy=strategy),
                      keep=keep, strategy=strategy)

    @app.get("/api/v1/datasets/{name}/distribution", summary="Each metric's mean, interval and percentiles")
    def distribution(name: str) -> list[dict]:
        return report(name, "distribution", lambda ds: ds.distribution())

    def rows(name: str, sql: str, params: dict | None = None) -> list[dict]:
        with view.dataset(name) as (_, cursor):
            return fetch_rows(cursor, sql, params)

    @app.get("/api/v1/datasets/{name}/flags", summary="What is wrong: the flags view")
    def flags(name: str, severity: str | None = None,
              limit: Annotated[int, Query(ge=1, le=PAGE)] = PAGE) -> list[dict]:
        return rows(name, "SELECT * FROM flags WHERE $severity IS NULL OR severity = $severity "
                          "ORDER BY CASE severity WHEN 'critical' THEN 0 WHEN 'warning' THEN 1 ELSE 2 END, "
                          "episode_index NULLS FIRST, metric LIMIT $limit", {"severity": severity, "limit": limit})

    @app.get("/api/v1/datasets/{name}/episodes", summary="The episodes view, a page at a time")
    def episodes(name: str, limit: Annotated[int, Query(ge=1, le=PAGE)] = PAGE,
                 offset: Annotated[int, Query(ge=0)] = 0) -> list[dict]:
        return rows(name, "SELECT * FROM episodes ORDER BY episode_index LIMIT $limit OFFSET $offset",
                    {"limit": limit, "offset": offset})

    @app.get("/api/v1/datasets/{name}/metrics", summary="episode_metrics, a page at a time")
    def metrics(name: str, limit: Annotated[int, Query(ge=1, le=PAGE)] = PAGE,
                offset: Annotated[int, Query(ge=0)] = 0) -> list[dict]:
        return rows(name, "SELECT * FROM episode_metrics ORDER BY episode_index LIMIT $limit OFFSET $offset",
                    {"limit": limit, "offset": offset})

    @app.get("/api/v1/datasets/{name}/episodes/{episode}/trace",
             summary="One episode's timestamps, actions and states (every n-th frame beyond max_points)")
    def trace(name: str, episode: int, max_points: Annotated[int, Query(ge=2, le=5000)] = TRACE_POINTS) -> dict:
        found = rows(name, "SELECT n_frames FROM episodes WHERE episode_index = $e", {"e": episode})
        if not found:
            raise HTTPException(404, f"dataset {name} has no episode {episode}")
        stride = max(1, -(-found[0]["n_frames"] // max_points))
        frames = rows(name, "SELECT frame_index, timestamp, action, state FROM steps WHERE episode_index = $e "
                            "AND frame_index % $stride = 0 ORDER BY frame_index", {"e": episode, "stride": stride})
        return {"episode_index": episode, "n_frames": found[0]["n_frames"], "stride": stride,
                "frame_index": [f["frame_index"] for f in frames], "timestamp": [f["timestamp"] for f in frames],
                "action": [f["action"] for f in frames], "state": [f["state"] for f in frames]}

    @app.get("/api/v1/datasets/{name}/history",
             summary="calibra run's history of this dataset's source: one row per run and metric (empty without)")
    def history(name: str) -> list[dict]:
        source = view.opened(name).info["source"]
        try:
            return rows(name, "SELECT r.started_at, r.score, r.verdict, m.* FROM metric_history m "
                              "JOIN audit_runs r USING (run_id, dataset) WHERE r.source = $source "
                              "ORDER BY r.started_at, m.metric", {"source": source})
        except CalibraError:
            return []  # no calibra run has recorded this workspace: the history views are absent

    @app.get("/api/v1/references", summary="The reference profiles (shipped and the workspace's)")
    def reference_profiles() -> list[dict]:
        return [{"name": n, "description": p.get("description"), "n_episodes": p.get("n_episodes"),
                 "control_mode": p.get("control_mode")} for n, p in sorted(references.all_references(home).items())]

    @app.post("/api/v1/sql", summary="A read-only SELECT over a dataset's views, or over nothing")
    async def sql(body: SqlRequest) -> dict:
        # Queued without holding a thread (the other endpoints' pool stays free): at most
        # SQL_CONCURRENCY worker processes at once, SQL_QUEUE requests waiting, the rest told to retry.
        if sql_limiter.borrowed_tokens + sql_limiter.statistics().tasks_waiting >= SQL_CONCURRENCY + SQL_QUEUE:
            raise HTTPException(429, f"{SQL_CONCURRENCY + SQL_QUEUE} SQL queries are running or waiting: "
                                     "try again shortly")
        return await anyio.to_thread.run_sync(run_query, body, limiter=sql_limiter)

    def run_query(body: SqlRequest) -> dict:
        if body.dataset is None:
            table, truncated = readonly_sql.run_isolated(None, None, None, body.sql, body.max_rows, sql_time_limit_s)
        else:
            opened = view.opened(body.dataset)
            table, truncated = readonly_sql.run_isolated(str(opened.folder / ws.CATALOG_DB), str(opened.folder),
                                                         opened.info, body.sql, body.max_rows, sql_time_limit_s)
        return {"columns": table.column_names, "rows": table.to_pylist(), "n_rows": table.num_rows,
                "truncated": truncated}

    return app
