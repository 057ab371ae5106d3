"""Stage 1: the quality filter, the per-episode quality score, and the noise regime that decides
whether the filter runs at all."""

from dataclasses import asdict, dataclass

from calibra.engine import catalog
from calibra.engine.open import Catalog
from calibra.reports import score as score_report
from calibra.reports.profile import control_mode as resolve_control_mode
from calibra.reports.query import fetch_rows

# Above this ratio of velocity discontinuities to jerk spikes the discontinuities come from
# contact (grasps, pushes), not glitches: the vel_disc threshold relaxes by CONTACT_RELAX.
CONTACT_RATIO, CONTACT_RELAX = 3.0, 3.0
# Share of episodes failing the filter that makes a dataset MODERATE, then HIGH noise.
MODERATE_SHARE, HIGH_SHARE = 0.05, 0.20
# The reason a demonstration its source marks success=False fails Stage 1.
FAILED_DEMO = "failed_demo"


@dataclass
class Thresholds:
    """Stage-1 limits (defaults documented in README and `calibra prune --help`)."""

    max_spike_rate: float = 0.12  # certify's warning level for position control
    max_vel_disc_rate: float = 0.30
    max_dropout: float = 0.05
    min_ldlj: float = -25.0  # below every shipped teleoperated reference's median (claim C003)
    min_length: int | None = None  # default: half the median episode length

    def as_params(self, median_length: float) -> dict:
        params = asdict(self)
        if params["min_length"] is None:
            params["min_length"] = int(0.5 * (median_length or 0))
        return params


def _regime_row(cat: Catalog, thresholds: Thresholds) -> dict:
    return fetch_rows(cat.con, catalog.render("coreset/regime"), {"max_dropout": thresholds.max_dropout})[0]


def episode_failures(cat: Catalog, params: dict, keep_failed: bool = True) -> list[dict]:
    """Each episode with the Stage-1 thresholds it breaks; ``failed_demo`` too unless ``keep_failed``."""
    return fetch_rows(cat.con, catalog.render("coreset/quality_filter"),
                   {**params, "drop_failed": not keep_failed})


def diagnose_regime(cat: Catalog, thresholds: Thresholds | None = None) -> dict:
    """LOW / MODERATE / HIGH noise, whether it is contact, why, and the configuration to use.

    Corruption (NaN values, frame-index gaps, dropped frames) or HIGH noise that contact does not
    explain turns the quality filter on; otherwise selection is diversity only.
    """
    thresholds = thresholds or Thresholds()
    row = _regime_row(cat, thresholds)
    ratio = row["vel_disc_to_spike"]
    contact = ratio is not None and ratio > CONTACT_RATIO
    params = thresholds.as_params(row["median_length"])
    if contact:
        params["max_vel_disc_rate"] *= CONTACT_RELAX
    failing = sum(1 for r in episode_failures(cat, params) if r["failed"])
    share = failing / row["n_episodes"] if row["n_episodes"] else 0.0
    level = "HIGH" if share >= HIGH_SHARE else "MODERATE" if share >= MODERATE_SHARE else "LOW"
    corrupt = row["nan_episodes"] + row["gap_episodes"] + row["dropout_episodes"]
    why = [f"{failing} of {row['n_episodes']} episodes ({share:.0%}) break a quality threshold"]
    if contact:
        why.append(f"velocity discontinuities outnumber jerk spikes {ratio:.1f} to 1: contact-driven, so the "
                   f"vel_disc threshold relaxes {CONTACT_RELAX:g}x")
    if corrupt:
        why.append(f"corruption: {row['nan_episodes']} episodes with NaN values, {row['gap_episodes']} with "
                   f"frame-index gaps, {row['dropout_episodes']} dropping more than "
                   f"{thresholds.max_dropout:.0%} of frames")
    apply_filter = bool(corrupt) or (level == "HIGH" and not contact)
    return {
        "regime": level,
        "contact": contact,
        "failing_share": share,
        "corruption_detected": bool(corrupt),
        "explanation": "; ".join(why),
        "recommended": {
            "quality_filter": apply_filter,
            "strategy": "facility-location" if level != "LOW" else "diversity",
            "thresholds": params,
        },
        "metrics": row,
    }


def episode_quality(cat: Catalog, control_mode: str | None = None) -> dict[int, float]:
    """episode_index -> quality in [0, 1] (the weighted mean of its score-curve points, by the
    curves of ``control_mode``, else of the mode score would use)."""
    curves = score_report.curves(resolve_control_mode(cat, None, control_mode)[0])
    out = score_report.run_on_curves(cat, "coreset/episode_quality", curves)
    return {r["episode_index"]: r["quality"] for r in out}
