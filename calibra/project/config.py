"""The project file, calibra.yml: the datasets a lab keeps, the reference each is held against,
and the checks they must pass. Read and checked in full before any dataset is opened: a bad key
is one line naming it."""

import re
from dataclasses import dataclass, field
from pathlib import Path

from calibra.errors import BadInput
from calibra.policies import POLICIES, POLICY_NAMES

PROJECT_FILES = ("calibra.yml", "calibra_project.yml")
SEVERITIES = ("warn", "error")
# What a dataset entry may hold besides its source: the options every dataset command takes.
DATASET_OPTIONS = {
    "action_key": str, "state_key": str, "format": str, "fps": (int, float), "obs_key_pos": str,
    "obs_key_quat": str, "state_topic": str, "action_topic": str, "split_gap_s": (int, float), "split_topic": str,
    "gripper_dims": list, "sigma_limit": (int, float),
}
# Keys of the file and of each dataset entry, with what they hold (the generated docs list them).
PROJECT_KEYS = {
    "name": "the project's name (default: its folder's)",
    "workspace": "where datasets, metrics and history live, relative to the file (default: $CALIBRA_HOME)",
    "checks": "checks every dataset must pass (a list; see below)",
    "sql_checks": "the folder of SQL checks, relative to the file (default: checks/)",
    "datasets": "name -> a dataset entry",
}
DATASET_KEYS = {
    "source": "a LeRobot folder, a Hub ID, an HDF5 file or folder, a TFDS folder, or MCAP bags (required)",
    "reference": "a reference profile's name (`calibra references`): `reference.p90` and the others read it",
    "policy": f"{POLICY_NAMES}: certify with that family's thresholds",
    "control_mode": "position or velocity",
    "checks": "checks for this dataset only, after the project's",
    "options": f"how to read the source: {', '.join(DATASET_OPTIONS)}",
}
_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]*$")
CONTROL_MODES = ("position", "velocity")


@dataclass
class CheckSpec:
    """One entry of a ``checks`` list, as written: a metric check or a change check."""

    text: str  # "dropout_rate < 0.02", or the change check's kind
    kind: str  # "metric" or "change"
    severity: str
    where: str  # the key path, for messages: datasets.grape.checks[2]
    options: dict = field(default_factory=dict)  # a change check's settings (metrics: [...])


@dataclass
class DatasetSpec:
    name: str
    source: str
    reference: str | None = None
    policy: str | None = None
    control_mode: str | None = None
    options: dict = field(default_factory=dict)
    checks: list[CheckSpec] = field(default_factory=list)


@dataclass
class Project:
    path: Path  # the project file
    name: str
    workspace: Path | None
    sql_checks: Path
    datasets: dict[str, DatasetSpec]
    checks: list[CheckSpec]

    def checks_for(self, dataset: DatasetSpec) -> list[CheckSpec]:
        return self.checks + dataset.checks


def find(path: str | Path | None) -> Path:
    """The project file: ``path`` itself, or calibra.yml / calibra_project.yml in it (default: here)."""
    where = Path(path or ".")
    if where.is_file():
        return where
    for name in PROJECT_FILES:
        if (where / name).is_file():
            return where / name
    raise BadInput(where, f"holds no {' or '.join(PROJECT_FILES)} (make one with `calibra init`)")


def _fail(path: Path, key: str, problem: str):
    raise BadInput(path, f"{key}: {problem}")


def _check_specs(path: Path, items, where: str) -> list[CheckSpec]:
    from calibra.engine.macros import scan
    from calibra.project.checks import CHANGE_CHECKS, parse_metric_check

    if items is None:
        return []
    if not isinstance(items, list):
        _fail(path, where, "must be a list of checks")
    specs = []
    for i, item in enumerate(items):
        key = f"{where}[{i}]"
        if isinstance(item, str):
            item = {"check": item}
        if not isinstance(item, dict):
            _fail(path, key, "must be a check (`check: dropout_rate < 0.02`) or a change (`change: metric_moved`)")
        unknown = set(item) - {"check", "change", "severity", "metrics"}
        if unknown:
            _fail(path, f"{key}.{sorted(unknown)[0]}", "is not a check key (check, change, severity, metrics)")
        severity = item.get("severity", "error")
        if severity not in SEVERITIES:
            _fail(path, f"{key}.severity", f"'{severity}' is not one of {', '.join(SEVERITIES)}")
        if ("check" in item) == ("change" in item):
            _fail(path, key, "needs one of `check:` (a metric check) or `change:` (a change check)")
        if "check" in item:
            text = str(item["check"])
            try:
                parse_metric_check(text, set(scan()))
            except ValueError as exc:
                _fail(path, f"{key}.check", str(exc))
            specs.append(CheckSpec(text, "metric", severity, key))
        else:
            kind = str(item["change"])
            if kind not in CHANGE_CHECKS:
                _fail(path, f"{key}.change", f"'{kind}' is not a change check ({', '.join(CHANGE_CHECKS)})")
            metrics = item.get("metrics")
            if metrics is not None and not (isinstance(metrics, list) and all(isinstance(m, str) for m in metrics)):
                _fail(path, f"{key}.metrics", "must be a list of metric names")
            specs.append(CheckSpec(kind, "change", severity, key, {"metrics": metrics} if metrics else {}))
    return specs


def _dataset(path: Path, name: str, entry) -> DatasetSpec:
    key = f"datasets.{name}"
    if not _NAME.match(str(name)):
        _fail(path, key, "a dataset's name is letters, digits, '.', '_' or '-'")
    if isinstance(entry, str):
        entry = {"source": entry}
    if not isinstance(entry, dict):
        _fail(path, key, "must be a source path or a mapping with `source:`")
    unknown = set(entry) - set(DATASET_KEYS)
    if unknown:
        _fail(path, f"{key}.{sorted(unknown)[0]}", f"is not a dataset key ({', '.join(DATASET_KEYS)})")
    if not entry.get("source"):
        _fail(path, f"{key}.source", "is missing: where the dataset is")
    source = str(entry["source"])
    local = (path.parent / source).expanduser()
    if local.exists():
        source = str(local.resolve())
    else:
        from calibra.adapters.hub import parse_hub_id

        if parse_hub_id(source) is None:
            _fail(path, f"{key}.source", f"'{source}' is neither a path that exists (relative to {path.name}) "
                                         "nor a Hub ID")
    options = entry.get("options") or {}
    if not isinstance(options, dict):
        _fail(path, f"{key}.options", "must be a mapping")
    for option, value in options.items():
        kind = DATASET_OPTIONS.get(option)
        if kind is None:
            _fail(path, f"{key}.options.{option}", f"is not a dataset option ({', '.join(DATASET_OPTIONS)})")
        if not isinstance(value, kind) or isinstance(value, bool):
            _fail(path, f"{key}.options.{option}", f"'{value}' has the wrong type")
    for text_key in ("reference", "policy", "control_mode"):
        if entry.get(text_key) is not None and not isinstance(entry[text_key], str):
            _fail(path, f"{key}.{text_key}", "must be a name")
    for text_key, allowed in (("policy", POLICIES), ("control_mode", CONTROL_MODES)):
        if entry.get(text_key) is not None and entry[text_key] not in allowed:
            _fail(path, f"{key}.{text_key}", f"'{entry[text_key]}' is not one of {', '.join(allowed)}")
    return DatasetSpec(name, source, entry.get("reference"), entry.get("policy"), entry.get("control_mode"),
                       dict(options), _check_specs(path, entry.get("checks"), f"{key}.checks"))


def _check_references(path: Path, project: "Project") -> None:
    """Every named reference exists, and every check that reads one has one."""
    from calibra.reports.references import all_references

    known = all_references(project.workspace)
    for name, d in project.datasets.items():
        if d.reference is not None and d.reference not in known:
            _fail(path, f"datasets.{name}.reference", f"'{d.reference}' is not a known reference profile "
                                                      f"(`calibra references` lists them)")
        if d.reference is None:
            for c in project.checks_for(d):
                if c.kind == "metric" and "reference." in c.text:
                    _fail(path, f"{c.where}.check", f"'{c.text}' reads a reference, and datasets.{name} has none "
                                                    "(add `reference:` to it)")


def load(path: str | Path | None = None) -> Project:
    """Read and check the project file (``path`` or the one in the current folder)."""
    import yaml

    path = find(path).resolve()
    try:
        data = yaml.safe_load(path.read_text(encoding="utf-8"))
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"line {mark.line + 1}" if mark else "the file"
        raise BadInput(path, f"{where}: not valid YAML ({getattr(exc, 'problem', None) or exc})") from None
    if not isinstance(data, dict):
        raise BadInput(path, "must be a mapping with a `datasets:` key")
    unknown = set(data) - set(PROJECT_KEYS)
    if unknown:
        _fail(path, sorted(unknown)[0], f"is not a project key ({', '.join(PROJECT_KEYS)})")
    datasets = data.get("datasets")
    if not isinstance(datasets, dict) or not datasets:
        _fail(path, "datasets", "needs at least one dataset (name: {source: PATH})")
    workspace = data.get("workspace")
    sql_checks = (path.parent / str(data.get("sql_checks") or "checks")).resolve()
    if data.get("sql_checks") and not sql_checks.is_dir():
        _fail(path, "sql_checks", f"'{data['sql_checks']}' is not a folder (relative to {path.name})")
    project = Project(
        path=path,
        name=str(data.get("name") or path.parent.name),
        workspace=(path.parent / str(workspace)).resolve() if workspace else None,
        sql_checks=sql_checks,
        datasets={str(n): _dataset(path, str(n), e) for n, e in datasets.items()},
        checks=_check_specs(path, data.get("checks"), "checks"),
    )
    _check_references(path, project)
    return project
