"""The metric registry: built by scanning macros/, one file per metric, header then body.

A header is a block of ``-- key: value`` lines. ``needs: view(col, ...)`` names the per-frame
view the macro aggregates and the columns passed to it, so the call is ``name(col, ...)`` grouped
by episode. ``negligible`` (optional) is the smallest difference from the dataset median that
means something, so float rounding is never an outlier. ``relative: dataset`` marks a metric that
reads dataset-wide constants (ranges, gripper dimensions), recomputed whenever the dataset changes.
``table: episode_features`` marks a vector-valued feature, shown by the episode_features view
instead of the scalar episode_metrics view (both read episode_metrics.parquet). When a definition changes, a new file
with a higher version sits beside the old one; the highest version of each name is loaded.
"""

import os
import re
from dataclasses import dataclass
from pathlib import Path

from calibra.errors import CalibraError
from calibra.resources import data_dir

MACROS_ENV = "CALIBRA_MACROS"  # a macros/ folder to use instead of the shipped one
REQUIRED = ("name", "version", "analyzer", "grain", "unit", "better", "needs", "description")
ANALYZERS = ("integrity", "temporal", "smoothness", "coverage", "task_structure")
_HEADER = re.compile(r"^--\s*(?P<key>[a-z_]+):\s*(?P<value>.*?)\s*$")
_NEEDS = re.compile(r"^(?P<view>\w+)\((?P<args>[\w\s,]*)\)$")


@dataclass(frozen=True)
class Macro:
    name: str
    version: int
    analyzer: str
    unit: str
    better: str  # lower | higher | none
    view: str
    args: tuple[str, ...]
    description: str
    citation: str
    negligible: float  # differences smaller than this are noise: never an outlier
    path: Path
    body: str
    relative: bool = False  # uses dataset-wide constants: recomputed whenever the dataset changes
    table: str = "episode_metrics"  # the view that shows it; episode_features for vector features

    @property
    def call(self) -> str:
        return f"{self.name}({', '.join(self.args)})"


def parse(path: Path) -> Macro:
    text = path.read_text()
    header: dict[str, str] = {}
    body_lines = []
    in_header = True
    for line in text.splitlines():
        m = _HEADER.match(line) if in_header else None
        if m:
            header[m.group("key")] = m.group("value")
        else:
            in_header = in_header and (not line.strip() or line.startswith("--"))
            body_lines.append(line)
    missing = [k for k in REQUIRED if k not in header]
    if missing:
        raise CalibraError(f"{path}: macro header lacks {', '.join(missing)}")
    needs = _NEEDS.match(header["needs"].replace(" ", ""))
    if not needs:
        raise CalibraError(f"{path}: 'needs' must read view(column, ...), not '{header['needs']}'")
    if header.get("table", "episode_metrics") not in ("episode_metrics", "episode_features"):
        raise CalibraError(f"{path}: table must be episode_metrics or episode_features")
    if header["analyzer"] not in ANALYZERS or path.parent.name != header["analyzer"]:
        raise CalibraError(f"{path}: analyzer '{header['analyzer']}' must be one of {ANALYZERS} "
                           f"and match the folder")
    return Macro(
        name=header["name"], version=int(header["version"]), analyzer=header["analyzer"],
        unit=header["unit"], better=header["better"], view=needs.group("view"),
        args=tuple(a for a in needs.group("args").split(",") if a),
        description=header["description"], citation=header.get("citation", ""),
        negligible=float(header.get("negligible", 0)),
        relative=header.get("relative", "").strip() == "dataset",
        table=header.get("table", "episode_metrics"),
        path=path, body="\n".join(body_lines).strip(),
    )


def scan(root: Path | None = None) -> dict[str, Macro]:
    """name -> the highest-version macro of that name under ``root`` (default: $CALIBRA_MACROS,
    else the shipped macros/)."""
    root = Path(root or os.environ.get(MACROS_ENV) or data_dir("macros"))
    latest: dict[str, Macro] = {}
    for path in sorted(root.glob("*/*.sql")):
        macro = parse(path)
        if macro.name not in latest or macro.version > latest[macro.name].version:
            latest[macro.name] = macro
    return dict(sorted(latest.items(), key=lambda kv: (ANALYZERS.index(kv[1].analyzer), kv[0])))


def markdown(macros: dict[str, Macro] | None = None) -> str:
    """docs/metrics.md: every shipped metric's header, by analyzer (``python -m calibra.engine.macros``)."""
    macros = macros or scan()
    lines = ["# Metrics", "",
             "Generated from the headers in `macros/` by `python -m calibra.engine.macros > docs/metrics.md`;",
             "a test fails when this file is out of date. Every metric is per episode; `dataset_metrics` holds",
             "each one's mean over episodes with a 95% bootstrap interval (1,000 resamples of episodes).", "",
             "Velocities are first differences of the action vector over the measured frame intervals.",
             "Frames slower than 5% of the episode's 95th-percentile speed are not moving. Gripper",
             "dimensions are those whose feature name contains \"gripper\", or `--gripper-dims`.", ""]
    for analyzer in ANALYZERS:
        group = [m for m in macros.values() if m.analyzer == analyzer]
        if not group:
            continue
        lines += [f"## {analyzer.replace('_', ' ')}", "",
                  "| metric | v | unit | better | definition | citation |", "| --- | --- | --- | --- | --- | --- |"]
        for m in group:
            lines.append(f"| `{m.name}` | {m.version} | {m.unit} | {m.better} | "
                         f"{m.description.replace('|', '/')} | {m.citation.replace('|', '/')} |")
        lines.append("")
    return "\n".join(lines)


if __name__ == "__main__":
    print(markdown(), end="")
