"""Each episode's PASS / WARN / FAIL, for `calibra watch`: certify's own rules and thresholds
applied to one episode at a time (sql/reports/episode_verdicts.sql), certify's landing findings
of that episode, and the live checks of its rate and clock. No second definition of anything:
the metrics are the macros' values in episode_metrics, the thresholds certify_rules.csv's.
"""

from calibra.engine.open import Catalog
from calibra.reports.audit import POLICY_CHUNKS
from calibra.reports.certify import finding_remedies, findings, run_rules
from calibra.reports.profile import control_mode as resolve_control_mode
from calibra.reports.query import fetch_rows

LEROBOT_TOLERANCE_S = 1e-4  # LeRobotDataset's default tolerance_s
VERDICTS = ("PASS", "WARN", "FAIL")


def drop_command(source: str, episodes: list[int]) -> str:
    """The command that writes ``source`` without ``episodes``."""
    return f"calibra fix {source} --out FIXED --drop-episodes {','.join(map(str, episodes))}"


def episode_verdicts(cat: Catalog, episodes: list[int], policy: str | None = None, control_mode: str | None = None,
                     tolerance_s: float = LEROBOT_TOLERANCE_S) -> list[dict]:
    """One verdict per episode of ``episodes``, in order: ``verdict``, the ``headline`` check
    (the worst; its metric, value and message), every failing or warning ``check``, the remedies,
    the episode's frames, effective rate and distance to its nearest neighbour, and the command
    that drops it."""
    if not episodes:
        return []
    mode, _ = resolve_control_mode(cat, None, control_mode)
    checks = run_rules(cat, "reports/episode_verdicts", {
        "episodes": episodes, "chunk": POLICY_CHUNKS.get(policy, 0), "control_mode": mode, "policy": policy or "",
        "fps": cat.info.get("fps") or 0, "tolerance_s": tolerance_s})
    remedies = finding_remedies()
    wanted = set(episodes)
    for f in (f for f in findings(cat, ("landing",)) if f["episode_index"] in wanted):
        checks.append({"episode_index": f["episode_index"], "check": f["metric"], "metric": f["metric"], "value": None,
                       "outcome": "fail" if f["severity"] == "critical" else "warn", "threshold": None,
                       "remediation": remedies.get(f["metric"], f"Investigate: {f['message']}"),
                       "message": f["message"]})
    facts = {r["episode_index"]: r for r in fetch_rows(
        cat.con, "SELECT e.episode_index, e.n_frames, m.median_dt_s, n.nearest_distance FROM episodes e "
                 "JOIN episode_metrics m USING (episode_index) LEFT JOIN episode_neighbours n USING (episode_index) "
                 "WHERE list_contains($episodes, e.episode_index)", {"episodes": episodes})}
    out = []
    for e in episodes:
        mine = [c for c in checks if c["episode_index"] == e and c["outcome"] in ("fail", "warn")]
        mine.sort(key=lambda c: c["outcome"] != "fail")
        verdict = "FAIL" if any(c["outcome"] == "fail" for c in mine) else "WARN" if mine else "PASS"
        fact = facts.get(e, {})
        dt = fact.get("median_dt_s")
        remediation = list(dict.fromkeys(c["remediation"] for c in mine))
        out.append({"episode_index": e, "verdict": verdict, "headline": mine[0] if mine else None,
                    "checks": [{k: c[k] for k in ("check", "metric", "value", "outcome", "threshold", "message")}
                               for c in mine],
                    "remediation": remediation, "n_frames": fact.get("n_frames"),
                    "rate_hz": 1 / dt if dt else None, "nearest_distance": fact.get("nearest_distance"),
                    "drop_command": drop_command(cat.info["source"], [e]) if mine else None})
    return out
