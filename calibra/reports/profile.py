"""A dataset's reference profile: metric means, intervals and spread, plus what the dataset is."""

import datetime

from calibra import __version__
from calibra.engine import catalog
from calibra.engine.open import Catalog
from calibra.errors import BadInput
from calibra.reports.query import fetch_rows

CONTROL_MODES = ("position", "velocity")


def check_control_mode(mode: str | None) -> str | None:
    """``mode`` if it is a control mode calibra knows (or None); else BadInput."""
    if mode is not None and mode not in CONTROL_MODES:
        raise BadInput(mode, f"is not a control mode ({', '.join(CONTROL_MODES)})")
    return mode


def control_mode(cat: Catalog, reference: dict | None = None, requested: str | None = None) -> tuple[str, str | None]:
    """How the dataset's actions command the robot, and a note where that is a guess: ``requested``,
    else the reference profile's, else what landing recorded, else what the frames show
    (calibra.engine.control_mode); position where none says."""
    mode = requested or (reference or {}).get("control_mode") or cat.info.get("control_mode")
    if mode in CONTROL_MODES:
        return mode, None
    read = cat.info.get("control_mode_read")
    if read:
        return read["mode"], (f"control mode read from the data: {read['mode']} (of {read['episodes']} episodes read, "
                              f"{read['velocity_episodes']} move the state by the action's value, as a velocity "
                              "command does; pass --control-mode to say otherwise)")
    return "position", ("control mode unknown: position thresholds and curves applied (pass --control-mode "
                        "velocity for velocity or end-effector-delta actions)")


def scalar_metrics(cat: Catalog) -> list[str]:
    """The episode_metrics columns that hold one number per episode."""
    rows = fetch_rows(cat.con, "SELECT column_name, column_type FROM (DESCRIBE episode_metrics)")
    return [r["column_name"] for r in rows if r["column_name"] != "episode_index" and "[]" not in r["column_type"]]


def distribution(cat: Catalog) -> list[dict]:
    """Every metric's mean, 95% interval and 10th / 50th / 90th percentile over episodes."""
    sql = catalog.render("reports/metric_distribution", metric_columns=scalar_metrics(cat))
    return fetch_rows(cat.con, sql)


def profile(cat: Catalog, name: str, control_mode: str | None = None, description: str | None = None) -> dict:
    """The reference profile of an open dataset, as plain data (what references/NAME.json holds)."""
    info = cat.info
    level = fetch_rows(cat.con, "SELECT * FROM dataset_level")[0]
    metrics = {}
    for row in distribution(cat):
        metrics[row.pop("metric")] = row
    return {
        "name": name,
        "description": description,
        "source": info["source"],
        "format": info["format"],
        "format_version": info["format_version"],
        "robot": info.get("robot"),
        # What the user or the source says: the mode other datasets compared with this reference
        # are scored by. What the frames show is this dataset's own evidence, kept beside it.
        "control_mode": control_mode or info.get("control_mode") or "unknown",
        "control_mode_read": info.get("control_mode_read"),
        "fps": info["fps"],
        "action_dim": info.get("action_dim"),
        "state_dim": info.get("state_dim"),
        "n_episodes": info["n_episodes"],
        "n_frames": info["n_frames"],
        "fingerprint": info.get("fingerprint"),
        "created": datetime.date.today().isoformat(),
        "calibra_version": __version__,
        "macro_versions": info.get("macro_versions", {}),
        # version:hash of the code of every definition that computed these numbers (claims --check)
        "macro_keys": info.get("macro_keys", {}),
        "metrics": metrics,
        "dataset_level": level,
    }
