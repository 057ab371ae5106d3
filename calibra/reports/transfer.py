"""transfer: whether demonstrations of one embodiment (the source) can train a policy for
another (the target), over five dimensions, each DIRECT / ADAPT / DIFFICULT / INCOMPATIBLE with a
sentence, and the action type where it can be told.

- action dimensionality: equal (and the same names where both name them) is DIRECT; a wider
  source can be subset (ADAPT); a narrower one cannot cover the target's other dimensions
  (DIFFICULT down to half the target's width, INCOMPATIBLE below);
- control frequency, episode length: the larger over the smaller, against RATIO_LEVELS;
- trajectory smoothness: the gap in mean ldlj, against LDLJ_LEVELS;
- action range overlap: per shared dimension, the overlap of the two 1st-99th percentile ranges
  over their union, averaged (a range that only differs by scale still says "normalise").
"""

from calibra.dataset import Dataset
from calibra.exit_codes import ExitCode
from calibra.reports import two_datasets

SIDES = ("source", "target")
ORDER = ("DIRECT", "ADAPT", "DIFFICULT", "INCOMPATIBLE")
EXIT = {"DIRECT": ExitCode.OK, "ADAPT": ExitCode.OK, "DIFFICULT": ExitCode.WARN, "INCOMPATIBLE": ExitCode.FAIL}
# The larger over the smaller, at most: DIRECT, ADAPT, DIFFICULT (beyond: INCOMPATIBLE).
RATIO_LEVELS = {"control_frequency": (1.05, 2.0, 4.0), "episode_length": (1.5, 3.0, 6.0)}
LDLJ_LEVELS = (2.0, 5.0, 10.0)
OVERLAP_LEVELS = (0.8, 0.5, 0.2)  # at least: DIRECT, ADAPT, DIFFICULT
P1, P99 = 1, 99  # indices of the 1st and 99th percentiles in two_datasets.PROBS
EEF_WORDS = ("eef", "ee_", "cartesian", "xyz", "pose", "quat")


def _by_upper(value: float, limits) -> str:
    return next((ORDER[i] for i, limit in enumerate(limits) if value <= limit), ORDER[3])


def _dimensionality(source: dict, target: dict, m: two_datasets.Matching) -> dict:
    ds_, dt = int(source.get("action_dim") or 0), int(target.get("action_dim") or 0)
    if ds_ == dt and (m.by == "position" or not (m.unmatched_a or m.unmatched_b)):
        return {"level": "DIRECT", "why": f"both act in {dt} dimensions" + (" with the same names" if m.by == "name"
                                                                              else "")}
    if ds_ >= dt:
        return {"level": "ADAPT", "why": f"the {ds_}-D source can be subset to the target's {dt} dimensions"
                                         + (f" (by name: {len(m.pairs)} shared)" if m.by == "name" else "")}
    level = "DIFFICULT" if ds_ * 2 >= dt else "INCOMPATIBLE"
    return {"level": level, "why": f"the {ds_}-D source cannot cover the target's other {dt - ds_} of {dt} "
                                   "dimensions"}


def _ratio(name: str, a, b, unit: str) -> dict:
    if not a or not b:
        return {"level": "unmeasured", "why": f"{name.replace('_', ' ')} is unknown on one side"}
    r = max(a, b) / min(a, b)
    return {"level": _by_upper(r, RATIO_LEVELS[name]), "ratio": r,
            "why": f"{a:.3g} {unit} against {b:.3g} {unit} ({r:.2f}x)"}


def _smoothness(a, b) -> dict:
    if a is None or b is None:
        return {"level": "unmeasured", "why": "ldlj is undefined on one side"}
    gap = abs(a - b)
    return {"level": _by_upper(gap, LDLJ_LEVELS), "gap": gap, "why": f"mean ldlj {a:.3g} against {b:.3g}"}


def _overlap(con, m: two_datasets.Matching) -> dict:
    if not m.pairs:
        return {"level": "INCOMPATIBLE", "why": "no shared action dimension"}
    a, b = two_datasets.summaries(con, "source", "action"), two_datasets.summaries(con, "target", "action")
    per = []
    for i, j, name in m.pairs:
        if i not in a or j not in b:
            continue
        lo_a, hi_a, lo_b, hi_b = a[i]["q"][P1], a[i]["q"][P99], b[j]["q"][P1], b[j]["q"][P99]
        union = max(hi_a, hi_b) - min(lo_a, lo_b)
        inter = max(0.0, min(hi_a, hi_b) - max(lo_a, lo_b))
        per.append({"dimension": name, "overlap": inter / union if union > 0 else 1.0,
                    "source": [lo_a, hi_a], "target": [lo_b, hi_b]})
    if not per:
        return {"level": "unmeasured", "why": "no value on a shared dimension"}
    mean = sum(p["overlap"] for p in per) / len(per)
    level = next((ORDER[i] for i, floor in enumerate(OVERLAP_LEVELS) if mean >= floor), ORDER[3])
    return {"level": level, "overlap": mean, "dimensions": per,
            "why": f"the 1st-99th percentile ranges overlap {mean:.0%} on average over {len(per)} dimensions"}


def action_type(con, side: str, info: dict) -> str:
    """absolute joint, absolute EEF or delta where it can be told, else unknown: deltas sit near zero
    (mean under half a standard deviation on most dimensions) and change sign often."""
    names = " ".join(two_datasets.dimension_names(info, "action") or []).lower()
    summary = two_datasets.summaries(con, side, "action")
    if not summary:
        return "unknown"
    centred = sum(abs(s["mean"]) < 0.5 * s["std"] for s in summary.values() if s["std"] > 0)
    if centred > len(summary) / 2:
        return "delta"
    return "absolute EEF" if any(w in names for w in EEF_WORDS) else "absolute joint" if names else "unknown"


def _ldlj(ds: Dataset):
    return (two_datasets.metric_means(ds).get("ldlj") or {}).get("mean")


def compare(source: Dataset, target: Dataset) -> dict:
    """The transfer report of two open datasets (what `calibra transfer --json` prints)."""
    con = two_datasets.connect(source, target, SIDES)
    try:
        m = two_datasets.match(source.info, target.info, "action")
        types = {side: action_type(con, side, ds.info) for side, ds in zip(SIDES, (source, target), strict=True)}
        overlap = _overlap(con, m)
    finally:
        con.close()

    dims = {
        "action_dimensionality": _dimensionality(source.info, target.info, m),
        "control_frequency": _ratio("control_frequency", two_datasets.rate(source), two_datasets.rate(target), "Hz"),
        "trajectory_smoothness": _smoothness(_ldlj(source), _ldlj(target)),
        "episode_length": _ratio("episode_length", two_datasets.median_length(source),
                                 two_datasets.median_length(target), "frames"),
        "action_range_overlap": overlap,
    }
    if "unknown" not in types.values() and types["source"] != types["target"]:
        dims["action_type"] = {"level": "DIFFICULT", "why": f"{types['source']} actions against {types['target']}"}
    measured = [d["level"] for d in dims.values() if d["level"] in ORDER]
    overall = max(measured, key=ORDER.index) if measured else "INCOMPATIBLE"
    return {"source": source.info["source"], "target": target.info["source"], "level": overall,
            "exit_code": int(EXIT[overall]), "dimensions": dims, "action_type": types,
            "matching": m.as_dict(), "recommendations": _recommendations(dims, m),
            "notes": two_datasets.rate_notes(source, "source") + two_datasets.rate_notes(target, "target")}


def _recommendations(dims: dict, m: two_datasets.Matching) -> list[str]:
    out = []
    if dims["action_dimensionality"]["level"] == "ADAPT":
        out.append("subset or map the source's action dimensions to the target's (calibra retarget)")
    if dims["action_dimensionality"]["level"] in ("DIFFICULT", "INCOMPATIBLE"):
        out.append(f"the target's dimensions {m.unmatched_b[:8]}{' …' if len(m.unmatched_b) > 8 else ''} have no "
                   "source counterpart: train them from target data, and weight the source lower")
    if dims["action_range_overlap"]["level"] not in ("DIRECT", "unmeasured"):
        out.append("normalise each action dimension per dataset before mixing them")
    if dims["control_frequency"]["level"] not in ("DIRECT", "unmeasured"):
        out.append("resample the source to the target's control rate")
    if dims["trajectory_smoothness"]["level"] not in ("DIRECT", "unmeasured"):
        out.append("the motion styles differ: weight the source lower or filter its jerkiest episodes")
    if "action_type" in dims:
        out.append("convert the action representation (absolute and delta, joint and end-effector) before mixing")
    return out
