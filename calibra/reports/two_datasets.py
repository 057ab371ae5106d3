"""Two landed datasets side by side, for sim2real and transfer: one DuckDB connection with both
catalogs ATTACHed, their dimensions matched (by name where both name them, else by position),
and per-dimension summaries, shared-bin counts and bounded frame samples, all computed by DuckDB
over the two `steps` views. Frames never become Python lists; only summaries and samples of a
bounded size come back."""

from __future__ import annotations

from dataclasses import dataclass, field

import duckdb

from calibra.dataset import Dataset
from calibra.engine import catalog, kernels
from calibra.engine import workspace as ws
from calibra.errors import BadInput
from calibra.lazy import np
from calibra.reports.audit import episode_rates
from calibra.reports.query import fetch_rows

PROBS = [i / 100 for i in range(101)]  # the quantile grid W1 and KS are read from (exact quantile_disc)
BINS = 32
SAMPLE_FRAMES = 1000  # per side, for the joint (energy) test: about this many, chosen by a hash
SAMPLE_TRANSITIONS = 20000  # per side, for the dynamics gap


def connect(a: Dataset, b: Dataset, names: tuple[str, str]) -> duckdb.DuckDBPyConnection:
    """An in-memory connection with the two catalogs attached read-only as ``names``."""
    con = catalog.prepare(duckdb.connect())
    for ds, name in zip((a, b), names, strict=True):
        path = str(ds.workspace / ws.CATALOG_DB).replace("'", "''")
        con.execute(f"ATTACH '{path}' AS {name} (READ_ONLY)")
    return con


def dimension_names(info: dict, role: str) -> list[str] | None:
    """A role's dimension names where the source gives one per dimension."""
    key = info.get("action_key" if role == "action" else "state_key")
    feature = next((f for f in info.get("features") or [] if f["name"] == key), None)
    names = (feature or {}).get("names")
    width = int(info.get(f"{role}_dim") or 0)
    return [str(n) for n in names] if names and len(names) == width else None


@dataclass
class Matching:
    """Which dimension of side a goes with which of side b (0-based), and what is left over."""

    role: str
    pairs: list[tuple[int, int, str]]  # (a's dimension, b's, the name shown)
    by: str  # "name" or "position"
    unmatched_a: list[str] = field(default_factory=list)
    unmatched_b: list[str] = field(default_factory=list)

    def as_dict(self) -> dict:
        return {"role": self.role, "by": self.by, "shared": [p[2] for p in self.pairs],
                "unmatched": {"a": self.unmatched_a, "b": self.unmatched_b}}


def match(info_a: dict, info_b: dict, role: str, strict_names: bool = False) -> Matching:
    """Dimensions by name where both sides name them and share names; else by position over the
    narrower width (the rest named as unmatched, never dropped silently). With ``strict_names``,
    two sides that both name their dimensions, share no name and differ in width share nothing
    (of the same width, the names are taken for two spellings of one layout: by position)."""
    width_a, width_b = int(info_a.get(f"{role}_dim") or 0), int(info_b.get(f"{role}_dim") or 0)
    names_a, names_b = dimension_names(info_a, role), dimension_names(info_b, role)
    label_a = names_a or [f"{role}[{i}]" for i in range(width_a)]
    label_b = names_b or [f"{role}[{i}]" for i in range(width_b)]
    if names_a and names_b and set(names_a) & set(names_b):
        where_b = {n: i for i, n in enumerate(names_b)}
        pairs = [(i, where_b[n], n) for i, n in enumerate(names_a) if n in where_b]
        return Matching(role, pairs, "name", [n for n in names_a if n not in where_b],
                        [n for n in names_b if n not in set(names_a)])
    if strict_names and names_a and names_b and width_a != width_b:
        return Matching(role, [], "name", label_a, label_b)
    n = min(width_a, width_b)
    pairs = [(i, i, label_a[i] if label_a[i] == label_b[i] else f"{label_a[i]} ~ {label_b[i]}") for i in range(n)]
    return Matching(role, pairs, "position", label_a[n:], label_b[n:])


def summaries(con, side: str, role: str) -> dict[int, dict]:
    """0-based dimension -> n, lo, hi, mean, std and the quantile function q (at PROBS)."""
    sql = catalog.render("two_datasets/dimension_summary", side=side, role=role)
    return {int(r["d"]) - 1: {**r, "q": np.asarray(r["q"], dtype=np.float64)}
            for r in fetch_rows(con, sql, {"probs": PROBS})}


def bin_counts(con, side: str, role: str, dims: list[int], lows: list[float],
               highs: list[float]) -> dict[int, np.ndarray]:
    """0-based dimension -> its counts in BINS bins over the given edges."""
    sql = catalog.render("two_datasets/dimension_bins", side=side, role=role)
    out = {d: np.zeros(BINS) for d in dims}
    rows = fetch_rows(con, sql, {"dims": [d + 1 for d in dims], "lows": lows, "highs": highs, "bins": BINS})
    for r in rows:
        out[int(r["d"]) - 1][int(r["bin"])] += r["n"]
    return out


def _keep(n_frames: int, wanted: int) -> float:
    return min(1.0, wanted / max(n_frames, 1))


def sample_frames(con, side: str, n_frames: int, with_state: bool) -> dict[str, np.ndarray]:
    """About SAMPLE_FRAMES of a side's frames (the same ones every run): action (and state) matrices."""
    sql = catalog.render("two_datasets/sample_frames", side=side, with_state=with_state)
    table = con.sql(sql, params={"keep": _keep(n_frames, SAMPLE_FRAMES)}).to_arrow_table()
    out = {"episode_index": table["episode_index"].to_numpy()}
    for role in ("action", "state") if with_state else ("action",):
        x, ok, _ = kernels.list_rows(table[role].combine_chunks(), None)
        out[role] = x[ok] if x is not None else np.empty((0, 0))
    return out


def sample_transitions(con, side: str, n_frames: int) -> dict[str, np.ndarray] | None:
    """About SAMPLE_TRANSITIONS (state, action, next state) rows of a side, with their episodes."""
    sql = catalog.render("two_datasets/sample_transitions", side=side)
    table = con.sql(sql, params={"keep": _keep(n_frames, SAMPLE_TRANSITIONS)}).to_arrow_table()
    out = {"episode_index": table["episode_index"].to_numpy()}
    rows = np.ones(table.num_rows, dtype=bool)
    for role in ("state", "action", "next_state"):
        x, ok, _ = kernels.list_rows(table[role].combine_chunks(), None)
        if x is None:
            return None
        out[role], rows = x, rows & ok
    return {k: v[rows] for k, v in out.items()}


def rate(ds: Dataset) -> float | None:
    """The dataset's control rate: the middle of its episodes' rates (they agree, or a finding says not)."""
    r = episode_rates(ds.con)
    return None if r["min"] is None else (r["min"] + r["max"]) / 2


def median_length(ds: Dataset) -> float:
    return float(ds.con.execute("SELECT median(n_frames) FROM episodes").fetchall()[0][0] or 0)


def metric_means(ds: Dataset) -> dict[str, dict]:
    """metric -> its dataset mean and 95% interval (dataset_metrics)."""
    rows = fetch_rows(ds.con, "SELECT metric, mean, ci_low, ci_high FROM dataset_metrics")
    return {r["metric"]: r for r in rows}


RATE_FINDINGS = ("fps_unknown", "fps_estimated", "fps_differs")  # what landing says where it had to guess


def rate_notes(ds: Dataset, side: str) -> list[str]:
    """What landing had to assume about a side's control rate, said where the rates are compared."""
    rows = fetch_rows(ds.con, "SELECT message FROM findings WHERE \"check\" IN (SELECT unnest($checks))",
                   {"checks": list(RATE_FINDINGS)})
    return [f"{side}: {r['message'].replace('pass --fps', f'pass --{side}-option fps=HZ')}" for r in rows]


def check_pair(a: str, b: str, options_a: dict, options_b: dict) -> None:
    """The same source twice with different options would land into one workspace folder."""
    if a == b and options_a != options_b:
        raise BadInput(a, "is given twice with different options: both would land in one workspace folder "
                          "(copy it, or give the same options)")
