"""calibra prune as plain data: Stage 1 (quality filter, when the regime calls for it or the user
asks), Stage 2 (a selection strategy on the features), the result as coreset.json and as the
``coreset`` table of the workspace."""

from __future__ import annotations

import math

from calibra import __version__
from calibra.coreset import features, strategies, world_model
from calibra.coreset.quality import FAILED_DEMO, Thresholds, diagnose_regime, episode_failures, episode_quality
from calibra.engine import catalog
from calibra.engine import workspace as ws
from calibra.engine.open import Catalog
from calibra.errors import BadInput, CalibraError
from calibra.lazy import np, pa
from calibra.reports.query import fetch_rows

STRATEGIES = ("diversity", "kcenter", "facility-location", "herding", "random", "influence", "world-model")
DEFAULT_ENTROPY_WEIGHT = 0.4


def _zscore(values: np.ndarray) -> np.ndarray:
    finite = np.isfinite(values)
    if finite.sum() < 2:
        return np.zeros_like(values)
    v = np.where(finite, values, np.nanmedian(values))
    std = v.std()
    return (v - v.mean()) / std if std > 0 else np.zeros_like(v)


def _signals(cat: Catalog) -> dict[int, dict]:
    """episode_index -> nearest_distance, contact_density, action_entropy_bits_per_dim."""
    return {r["episode_index"]: r for r in fetch_rows(cat.con, catalog.render("coreset/episode_signals"))}


def _column(signals: dict[int, dict], ids: np.ndarray, name: str) -> np.ndarray:
    return np.array([np.nan if (signals.get(int(e)) or {}).get(name) is None else float(signals[int(e)][name])
                     for e in ids])


def _select(strategy: str, X: np.ndarray, k: int, rng, weights, cat: Catalog, pool_ids: np.ndarray) -> dict:
    """Run one strategy on the pool's features: the chosen rows and what the strategy reports."""
    info: dict = {}
    if strategy == "diversity":
        start = int(np.argmin(((X - X.mean(axis=0)) ** 2).sum(axis=1)))  # the most typical episode first
        order = strategies.farthest_point(X, k, start, weights)
    elif strategy == "kcenter":
        order, info["covering_radius"] = strategies.kcenter(X, k, rng)
    elif strategy == "facility-location":
        order, info["objective"] = strategies.facility_location(X, k)
    elif strategy == "herding":
        order = strategies.herding(X, k)
    elif strategy == "random":
        order = [int(i) for i in rng.permutation(X.shape[0])[:k]]
    elif strategy == "influence":
        signals = _signals(cat)
        score = sum(_zscore(_column(signals, pool_ids, name))
                    for name in ("nearest_distance", "contact_density", "action_entropy_bits_per_dim"))
        order = [int(i) for i in np.argsort(-score, kind="stable")[:k]]
        info["influence"] = {int(pool_ids[i]): float(score[i]) for i in order}
    elif strategy == "world-model":
        errors = world_model.prediction_errors(cat, [int(e) for e in pool_ids])
        error = np.array([errors.get(int(e), {}).get("error", -np.inf) for e in pool_ids])
        order = [int(i) for i in np.argsort(-error, kind="stable")[:k]]
        info["reasons"] = world_model.reasons(errors, [int(pool_ids[i]) for i in order[:10]])
    else:
        raise BadInput(strategy, f"is not a strategy ({', '.join(STRATEGIES)})")
    return {"order": order, **info}


def choose(cat: Catalog, keep: float = 0.3, strategy: str = "diversity", thresholds: Thresholds | None = None,
           quality_filter: bool | None = None, quality_only: bool = False, policy: str | None = None,
           entropy_weight: float = DEFAULT_ENTROPY_WEIGHT, seed: int = 0, candidates: list[int] | None = None,
           keep_failed: bool = False, control_mode: str | None = None) -> dict:
    """Choose a coreset of ``keep`` of the episodes and return it (nothing is written).

    Args:
        keep: the fraction of the candidate episodes to keep (0 < keep <= 1).
        strategy: one of STRATEGIES.
        thresholds: Stage-1 limits (Thresholds() defaults).
        quality_filter: force Stage 1 on or off; None lets diagnose_regime decide.
        quality_only: keep the best-quality passing episodes, no diversity selection.
        policy: a policy family: weight the diversity strategy by action entropy (entropy_weight).
        seed: for the random start of kcenter and for random.
        candidates: choose among these episodes only (default: every episode); a held-out split
            for an experiment, say.
        keep_failed: keep the demonstrations the source marks as failed (success=False); by default
            they are dropped whether or not the quality filter runs.
        control_mode: position or velocity: the score curves the episodes' quality is read by
            (default: as score resolves it, see calibra.reports.profile.control_mode).
    """
    check_options(keep, strategy)
    thresholds = thresholds or Thresholds()
    regime = diagnose_regime(cat, thresholds)
    params = regime["recommended"]["thresholds"]
    if quality_only:
        applied, why = True, "--quality-only: the filter and the quality ranking are the whole selection"
    elif quality_filter is not None:
        applied, why = quality_filter, "asked for" if quality_filter else "turned off"
    else:
        applied = regime["recommended"]["quality_filter"]
        why = (f"corruption or {regime['regime']} noise detected ({regime['explanation']})" if applied else
               f"no corruption detected and {regime['regime']} noise: diversity only ({regime['explanation']})")
    ids, X = features.load(cat)
    if candidates is not None:
        mask = np.isin(ids, np.asarray(candidates, dtype=np.int64))
        ids, X = ids[mask], X[mask]
    failures = {r["episode_index"]: r["failed"] for r in episode_failures(cat, params, keep_failed)}
    # A demonstration its source marks as failed is dropped even where the filter does not run.
    fail_ids = sorted(e for e in ids.tolist() if failures.get(e) and (applied or FAILED_DEMO in failures[e]))
    pool_mask = ~np.isin(ids, fail_ids)
    pool_ids = ids[pool_mask]
    if len(ids) and not len(pool_ids):
        raise CalibraError(_nothing_passes(cat.info["source"], [failures[e] for e in fail_ids], params))
    asked = coreset_size(keep, len(ids))
    k = min(asked, len(pool_ids))
    quality = episode_quality(cat, control_mode)
    rng = np.random.default_rng(seed)
    info: dict = {}
    if quality_only:
        order = sorted(range(len(pool_ids)), key=lambda i: (-quality.get(int(pool_ids[i]), 0.0), int(pool_ids[i])))
        order = order[:k]
        method = "quality ranking"
    else:
        weights = None
        if strategy == "diversity":
            q = np.array([quality.get(int(e), 0.5) for e in pool_ids])
            weights = 0.5 + 0.5 * q  # between two equally novel episodes, the better one
            if policy:
                ent = _column(_signals(cat), pool_ids, "action_entropy_bits_per_dim")
                span = np.nanmax(ent) - np.nanmin(ent) if np.isfinite(ent).any() else 0.0
                ent = np.nan_to_num((ent - np.nanmin(ent)) / span if span > 0 else np.full_like(ent, 0.5), nan=0.5)
                weights = weights * ((1 - entropy_weight) + entropy_weight * ent)
        info = _select(strategy, X[pool_mask], k, rng, weights, cat, pool_ids)
        order = info.pop("order")
        method = strategy + (f" (entropy-weighted for {policy}, weight {entropy_weight:g})" if policy and
                             strategy == "diversity" else "")
    kept = [int(pool_ids[i]) for i in order]
    kept_set = set(kept)
    pruned = sorted(int(e) for e in pool_ids if int(e) not in kept_set)
    novelty = {e: r["nearest_distance"] for e, r in _signals(cat).items()}
    rank = {e: i for i, e in enumerate(kept)}
    episodes = [{"episode_index": int(e),
                 "decision": "keep" if e in kept_set else "quality_fail" if e in fail_ids else "diversity_pruned",
                 "rank": rank.get(int(e)), "quality": quality.get(int(e)), "diversity": novelty.get(int(e)),
                 "failed": failures.get(int(e)) or []} for e in ids.tolist()]
    result = {
        "dataset": cat.folder.name,
        "source": cat.info["source"],
        "fingerprint": cat.info.get("fingerprint"),
        "calibra_version": __version__,
        "strategy": "quality-only" if quality_only else strategy,
        "method": method,
        "parameters": {"keep": keep, "seed": seed, "policy": policy, "entropy_weight": entropy_weight,
                       "thresholds": params, "feature": f"{features.FEATURE}, standardised, "
                                                        f"{features.COMPONENTS} principal components"},
        "quality_filter": {"applied": applied, "why": why},
        "regime": regime,
        "keep_episode_ids": sorted(kept),
        "selection_order": kept,
        "quality_fail_ids": fail_ids,
        "diversity_pruned_ids": pruned,
        "summary": {"original": int(len(ids)), "quality_failures": len(fail_ids), "diversity_pruned": len(pruned),
                    "coreset": len(kept), "method": method},
        "episodes": episodes,
        **info,
    }
    if k < asked:
        result["note"] = (f"only {len(pool_ids)} episodes pass the quality filter: the coreset holds all of them, "
                          f"fewer than the {asked} asked for")
    return result


def check_options(keep: float, strategy: str) -> None:
    """The options a coreset is chosen with, checked before any work."""
    if not (isinstance(keep, int | float) and 0 < keep <= 1):
        raise BadInput(str(keep), "--keep must be a fraction in (0, 1]")
    if strategy not in STRATEGIES:
        raise BadInput(strategy, f"is not a strategy ({', '.join(STRATEGIES)})")


def coreset_size(keep: float, n: int) -> int:
    """``keep`` of ``n`` episodes, rounded up: any non-empty pool keeps at least one."""
    return min(n, math.ceil(keep * n - 1e-9)) if n else 0


# What each Stage-1 failure says and the option that relaxes it.
_RELAX = {"nan_values": "repair the NaN values", "jerk_spike_rate": "--max-spike-rate",
          "vel_disc_rate": "--max-vel-disc-rate", "dropout_rate": "--max-dropout", "ldlj": "--min-ldlj",
          "length": "--min-length", FAILED_DEMO: "--keep-failed"}


def _nothing_passes(source: str, failed: list[list[str]], params: dict) -> str:
    counts: dict[str, int] = {}
    for reasons in failed:
        for reason in reasons:
            counts[reason] = counts.get(reason, 0) + 1
    shown = ", ".join(f"{n} fail {reason}" for reason, n in sorted(counts.items(), key=lambda kv: -kv[1]))
    relax = ", ".join(dict.fromkeys(_RELAX[r] for r in counts))
    return (f"{source}: the quality filter rejects all {len(failed)} episodes ({shown}); relax {relax}, "
            f"or pass --no-quality-filter")


def write_choice(cat: Catalog, keep: list[int], strategy: str, parameters: dict) -> dict:
    """Keep ``keep`` (in that order of preference) as the coreset table, chosen by another command
    (sim2real --select-nearest); return the coreset's summary."""
    ids = [r[0] for r in cat.con.execute("SELECT episode_index FROM episodes ORDER BY 1").fetchall()]
    rank = {int(e): i for i, e in enumerate(keep)}
    episodes = [{"episode_index": e, "decision": "keep" if e in rank else "not_selected", "rank": rank.get(e),
                 "quality": None, "diversity": None, "failed": []} for e in ids]
    result = {"strategy": strategy, "parameters": parameters, "episodes": episodes}
    write_table(cat, result)
    return {"strategy": strategy, "keep_episode_ids": sorted(rank), "parameters": parameters}


def write_table(cat: Catalog, result: dict) -> None:
    """coreset.parquet in the workspace; the catalog's ``coreset`` view appears at its next build."""
    rows = result["episodes"]
    table = pa.table({
        "episode_index": pa.array([r["episode_index"] for r in rows], pa.int64()),
        "decision": pa.array([r["decision"] for r in rows], pa.string()),
        "rank": pa.array([r["rank"] for r in rows], pa.int64()),
        "quality": pa.array([r["quality"] for r in rows], pa.float64()),
        "diversity": pa.array([r["diversity"] for r in rows], pa.float64()),
        "failed": pa.array([r["failed"] for r in rows], pa.list_(pa.string())),
        "strategy": pa.array([result["strategy"]] * len(rows), pa.string()),
    })
    ws.write_parquet(cat.folder / ws.CORESET_PARQUET, table, metadata={"parameters": result["parameters"]})
    # The catalog is rebuilt (views only; metrics are reused) at the next open, with the coreset view.
    info_path = cat.folder / ws.DATASET_JSON
    info = dict(cat.info)
    info.pop("catalog_signature", None)
    ws.write_json(info_path, info)
