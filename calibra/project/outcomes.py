"""Measured outcomes: the success rate a policy trained on a dataset reached, recorded with the
dataset's fingerprint, its predictor features, the policy, the predictor's version and the date.
Append-only, one Parquet file per record under ``<workspace>/outcomes`` (written under a
temporary name, then renamed: a crash leaves no half record); the ``outcomes`` view in every
catalog reads them."""

from __future__ import annotations

import functools
import json
import uuid
from datetime import datetime, timezone
from pathlib import Path

from calibra import __version__
from calibra.engine import workspace as ws
from calibra.errors import BadInput
from calibra.lazy import pa, pq


@functools.cache
def schema() -> pa.Schema:
    return pa.schema([
        ("recorded_at", pa.timestamp("us", tz="UTC")), ("dataset", pa.string()), ("source", pa.string()),
        ("fingerprint", pa.string()), ("policy", pa.string()), ("measured", pa.float64()),
        ("predicted", pa.float64()), ("predictor_version", pa.string()), ("reference", pa.string()),
        ("control_mode", pa.string()), ("features", pa.string()),
        ("metric_means", pa.string()), ("note", pa.string()), ("calibra_version", pa.string()),
    ])


def folder(home: Path) -> Path:
    return Path(home) / ws.OUTCOMES_DIR


def present(home: Path) -> bool:
    d = folder(home)
    return d.is_dir() and any(d.glob("*.parquet"))


def check_rate(rate: float) -> float:
    if not 0.0 <= rate <= 1.0:
        raise BadInput(str(rate), "--record-outcome is a success rate between 0 and 1 (0.82 for 82%)")
    return rate


def record(home: Path, row: dict) -> Path:
    """Append one outcome; returns its file."""
    check_rate(row["measured"])
    now = datetime.now(timezone.utc)
    full = {"recorded_at": now, "calibra_version": __version__, **row,
            "features": json.dumps(row["features"]), "metric_means": json.dumps(row.get("metric_means") or {})}
    table = pa.Table.from_pylist([{k: full.get(k) for k in schema().names}], schema=schema())
    path = folder(home) / f"{now:%Y%m%dT%H%M%S%f}-{uuid.uuid4().hex[:8]}.parquet"
    ws.write_parquet(path, table)
    return path


def load(home: Path, policy: str | None = None, reference: str | None = None, any_reference: bool = True,
         control_mode: str = "position") -> list[dict]:
    """Every recorded outcome (of ``policy``'s, where given; with ``any_reference`` False, only
    those whose features were scored as ``reference`` and ``control_mode`` say), oldest first,
    features parsed."""
    d = folder(home)
    files = sorted(d.glob("*.parquet")) if d.is_dir() else []
    rows = [r for p in files for r in pq.read_table(p).to_pylist()]
    for r in rows:
        r["features"] = json.loads(r["features"] or "{}")
        r["metric_means"] = json.loads(r["metric_means"] or "{}")
        r["control_mode"] = r.get("control_mode") or "position"  # recorded before scoring knew modes
    return [r for r in rows if (policy is None or r["policy"] == policy)
            and (any_reference or (r.get("reference") == reference and r["control_mode"] == control_mode))]
