"""The metric registry: built by scanning macros/, one file per metric.

A metric is ``macros/<analyzer>/<name>.sql`` (a DuckDB macro, header then body) or, where SQL
cannot express it well, ``macros/<analyzer>/<name>.py`` (a function carrying its header in the
``@metric`` decorator of calibra.metrics.define, run by the engine on flat frames). Each gets a
``code_hash`` over its body, or over its Python source and the calibra modules that source uses:
the materialiser keys every column on it, so an edited definition is never served stale.

A SQL header is a block of ``-- key: value`` lines. ``needs: view(col, ...)`` names the per-frame
view the macro aggregates and the columns passed to it, so the call is ``name(col, ...)`` grouped
by episode. ``negligible`` (optional) is the smallest difference from the dataset median that
means something, so float rounding is never an outlier. ``relative: dataset`` marks a metric that
reads dataset-wide constants (ranges, gripper dimensions), recomputed whenever the dataset changes.
``table: episode_features`` marks a vector-valued feature, shown by the episode_features view
instead of the scalar episode_metrics view (both read episode_metrics.parquet). When a definition changes, a new file
with a higher version sits beside the old one; the highest version of each name is loaded.
"""

import ast
import functools
import hashlib
import importlib.util
import os
import re
import sys
import threading
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path
from types import ModuleType

from calibra.errors import CalibraError
from calibra.metrics.define import ATTRIBUTE, spec_of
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
    code_hash: str = ""  # of the SQL body, or of the Python source and the calibra code it uses
    function: str = ""  # a Python metric's function in its file (view "frames"); "" for a SQL macro

    @property
    def is_python(self) -> bool:
        return bool(self.function)

    @property
    def kernel(self) -> Callable | None:
        """The Python definition, its module loaded on first use; None for a SQL macro."""
        return _kernel(self.path, self.body, self.function) if self.function else None

    @property
    def call(self) -> str:
        return f"{self.name}({', '.join(self.args)})"

    @property
    def key(self) -> str:
        """What a materialised column is valid for: the version and the code that computed it."""
        return f"{self.version}:{self.code_hash}"


PYTHON_VIEW = "frames"  # Python metrics read the frames of whole episodes, flat


def _digest(*parts: str) -> str:
    h = hashlib.sha256()
    for part in parts:
        h.update(part.encode())
    return h.hexdigest()[:16]


def split_header(text: str) -> tuple[dict[str, str], str]:
    """A SQL file's leading ``-- key: value`` lines (blank and other comment lines may sit among
    them) and the rest, its body. SQL macros and the SQL checks of a project share this layout."""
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
    return header, "\n".join(body_lines).strip()


def parse(path: Path) -> Macro:
    header, body = split_header(path.read_text())
    missing = [k for k in REQUIRED if k not in header]
    if missing:
        raise CalibraError(f"{path}: macro header lacks {', '.join(missing)}")
    needs = _NEEDS.match(header["needs"].replace(" ", ""))
    if not needs:
        raise CalibraError(f"{path}: 'needs' must read view(column, ...), not '{header['needs']}'")
    _check_placement(path, header["analyzer"], header.get("table", "episode_metrics"))
    return Macro(
        name=header["name"], version=int(header["version"]), analyzer=header["analyzer"],
        unit=header["unit"], better=header["better"], view=needs.group("view"),
        args=tuple(a for a in needs.group("args").split(",") if a),
        description=header["description"], citation=header.get("citation", ""),
        negligible=float(header.get("negligible", 0)),
        relative=header.get("relative", "").strip() == "dataset",
        table=header.get("table", "episode_metrics"),
        path=path, body=body, code_hash=_digest(body),
    )


def _check_placement(path: Path, analyzer: str, table: str) -> None:
    """A metric sits in its analyzer's folder and feeds one of the two metric views."""
    if table not in ("episode_metrics", "episode_features"):
        raise CalibraError(f"{path}: table must be episode_metrics or episode_features")
    if analyzer not in ANALYZERS or path.parent.name != analyzer:
        raise CalibraError(f"{path}: analyzer '{analyzer}' must be one of {ANALYZERS} and match the folder")


_MODULE_PREFIX = "calibra_macros."
_CALIBRA = Path(__file__).resolve().parents[1]  # the calibra package's folder


def _module_file(name: str) -> Path | None:
    """The source file of calibra module ``name`` (None for a name that is not one)."""
    if name != "calibra" and not name.startswith("calibra."):
        return None
    folder = _CALIBRA.joinpath(*name.split(".")[1:])
    for candidate in (folder.with_suffix(".py"), folder / "__init__.py"):
        if candidate.is_file():
            return candidate
    return None


# A top-level import of calibra code: ``import calibra.x`` or ``from calibra.x import a, b`` (the
# names possibly in parentheses over several lines).
_IMPORT = re.compile(r"^(?:import (?P<module>calibra[\w.]*)|from (?P<package>calibra[\w.]*) import "
                     r"(?:\((?P<group>[^)]*)\)|(?P<names>[^#\n]*)))", re.MULTILINE)


def _imported(text: str) -> list[Path]:
    """The calibra modules a file imports at its top level (``from calibra.x import y`` names the
    module calibra.x.y where that is one, else calibra.x). A regular expression, not a parse: it
    runs on every command, over every file a metric uses."""
    found = []
    for m in _IMPORT.finditer(text):
        if m["module"]:
            found.append(_module_file(m["module"]))
            continue
        names = [n.split(" as ")[0].strip() for n in (m["group"] or m["names"]).split(",")]
        found += [_module_file(f"{m['package']}.{n}") or _module_file(m["package"]) for n in names if n]
    return [path for path in found if path is not None]


class _Sources:
    """The calibra modules' texts and top-level imports, each read once per scan: twenty metrics
    share a handful of helper modules, which were read and searched once per metric and again to
    hash (300 reads for 30 files)."""

    def __init__(self) -> None:
        self._text: dict[Path, str] = {}
        self._imports: dict[Path, list[Path]] = {}

    def text(self, path: Path) -> str:
        if path not in self._text:
            self._text[path] = path.read_text()
        return self._text[path]

    def imports(self, path: Path, text: str | None = None) -> list[Path]:
        if path not in self._imports:
            self._imports[path] = _imported(self.text(path) if text is None else text)
        return self._imports[path]


def calibra_sources(path: Path, text: str | None = None, sources: _Sources | None = None) -> list[Path]:
    """A Python metric's file and the calibra modules it uses, transitively (itself first): what
    its code hash covers. Read from the import statements: nothing is run."""
    sources = sources or _Sources()
    seen: dict[Path, None] = {}
    pending = [(path, text)]
    while pending:
        current, source = pending.pop()
        if current in seen:
            continue
        seen[current] = None
        pending += [(p, None) for p in reversed(sources.imports(current, source)) if p not in seen]
    return list(seen)


def _headers(tree: ast.Module) -> list[tuple[str, dict]] | None:
    """(function, header) for each ``@metric(...)`` function of a file, read without running it;
    None when a decorator is not plain literals (the file is then run to read it)."""
    found = []
    for node in tree.body:
        for decorator in getattr(node, "decorator_list", []):
            call = decorator if isinstance(decorator, ast.Call) else None
            if call is None or getattr(call.func, "id", getattr(call.func, "attr", None)) != "metric":
                continue
            try:
                header = {k.arg: ast.literal_eval(k.value) for k in call.keywords}
            except ValueError:
                return None
            if None in header or call.args:  # **header or positional arguments
                return None
            found.append((node.name, header))
    return found or None


_LOADING = threading.RLock()  # the engine's worker threads ask for kernels at once


def _load_module(path: Path, text: str) -> ModuleType:
    # Named after the path and the content: an edited file is a new module, never the cached one.
    name = f"{_MODULE_PREFIX}{path.parent.name}.{path.stem}_{_digest(str(path.resolve()), text)}"
    with _LOADING:  # else a second thread could take the module from sys.modules half run
        if name in sys.modules:
            return sys.modules[name]
        spec = importlib.util.spec_from_file_location(name, path)
        module = importlib.util.module_from_spec(spec)
        sys.modules[name] = module
        try:
            exec(compile(text, str(path), "exec"), module.__dict__)
        except Exception as e:
            del sys.modules[name]
            raise CalibraError(f"{path}: the metric's Python does not load ({type(e).__name__}: {e})") from e
        return module


def _run_for_headers(path: Path, text: str) -> list[tuple[str, dict]]:
    """What ``_headers`` cannot read: the file's ``@metric`` functions, run."""
    module = _load_module(path, text)
    return [(name, asdict(getattr(value, ATTRIBUTE))) for name, value in vars(module).items()
            if hasattr(value, ATTRIBUTE) and getattr(value, "__module__", None) == module.__name__]


def parse_python(path: Path, sources: _Sources | None = None) -> list[Macro]:
    """The ``@metric`` functions of one Python file, as registry entries. The headers are read
    from the source, not run: a command whose metrics are materialised never imports a metric's
    module (nor numpy); the kernel is loaded when first computed. ``sources``: the calibra
    modules already read in this scan."""
    sources = sources or _Sources()
    text = path.read_text()
    try:
        tree = ast.parse(text, str(path))
    except SyntaxError as e:
        raise CalibraError(f"{path}: the metric's Python does not parse (line {e.lineno}: {e.msg})") from None
    headers = _headers(tree) or _run_for_headers(path, text)
    texts = [text, *(sources.text(p) for p in calibra_sources(path, text, sources)[1:])]
    found = []
    for function, header in headers:
        try:
            spec = spec_of(header)
        except (TypeError, ValueError) as e:
            raise CalibraError(f"{path}: {function}'s @metric header: {e}") from None
        _check_placement(path, spec.analyzer, spec.table)
        found.append(Macro(
            name=spec.name, version=spec.version, analyzer=spec.analyzer, unit=spec.unit, better=spec.better,
            view=PYTHON_VIEW, args=spec.needs, description=spec.description, citation=spec.citation,
            negligible=float(spec.negligible), path=path, body=text,
            relative=spec.relative, table=spec.table, code_hash=_digest(*texts), function=function,
        ))
    return found


@functools.cache
def _kernel(path: Path, text: str, function: str) -> Callable:
    return getattr(_load_module(path, text), function)


def module_of(macro: Macro) -> ModuleType | None:
    """The Python module a metric is defined in, loaded (None for a SQL macro)."""
    return _load_module(macro.path, macro.body) if macro.is_python else None


def shipped() -> Path:
    """The macros/ folder that ships with calibra."""
    return data_dir("macros")


def scan(root: Path | None = None) -> dict[str, Macro]:
    """name -> the highest-version macro of that name under ``root`` (default: $CALIBRA_MACROS,
    else the shipped macros/)."""
    root = Path(root or os.environ.get(MACROS_ENV) or data_dir("macros"))
    paths = sorted([*root.glob("*/*.sql"), *root.glob("*/*.py")])
    # Scanning parses and hashes every file: remember the result while no file changes.
    key = (str(root), tuple((str(p), p.stat().st_mtime_ns, p.stat().st_size) for p in paths))
    if key not in _SCANNED:
        latest: dict[str, Macro] = {}
        sources = _Sources()
        for path in paths:
            for macro in [parse(path)] if path.suffix == ".sql" else parse_python(path, sources):
                if macro.name not in latest or macro.version > latest[macro.name].version:
                    latest[macro.name] = macro
        _SCANNED[key] = dict(sorted(latest.items(), key=lambda kv: (ANALYZERS.index(kv[1].analyzer), kv[0])))
    return dict(_SCANNED[key])


_SCANNED: dict[tuple, dict[str, Macro]] = {}


def markdown(macros: dict[str, Macro] | None = None) -> str:
    """docs/metrics.md: every shipped metric's header, by analyzer (``python -m calibra.engine.macros``)."""
    macros = macros or scan()
    lines = ["# Metrics", "",
             "Generated from the headers in `macros/` by `python -m calibra.engine.macros > docs/metrics.md`;",
             "a test fails when this file is out of date. Every metric is per episode; `dataset_metrics` holds",
             "each one's mean over episodes with a 95% bootstrap interval (1,000 resamples of episodes).", "",
             "Each metric is one file in `macros/<analyzer>/` (the last column links it): a DuckDB macro",
             "(`.sql`), or, where SQL over vectors is slow or cannot say it, a Python function carrying",
             "this header in its `@metric` decorator (`.py`), run on the frames DuckDB streams flat.", "",
             "Velocities are first differences of the action vector over the measured frame intervals.",
             "Frames slower than 5% of the episode's 95th-percentile speed are not moving. Gripper",
             "dimensions are those whose feature name contains \"gripper\", or `--gripper-dims`.", ""]
    for analyzer in ANALYZERS:
        group = [m for m in macros.values() if m.analyzer == analyzer]
        if not group:
            continue
        lines += [f"## {analyzer.replace('_', ' ')}", "",
                  "| metric | v | unit | better | definition | citation | file |",
                  "| --- | --- | --- | --- | --- | --- | --- |"]
        for m in group:
            file = f"{m.analyzer}/{m.path.name}"
            lines.append(f"| `{m.name}` | {m.version} | {m.unit} | {m.better} | "
                         f"{m.description.replace('|', '/')} | {m.citation.replace('|', '/')} | "
                         f"[{m.path.suffix[1:]}](../macros/{file}) |")
        lines.append("")
    return "\n".join(lines)


if __name__ == "__main__":
    print(markdown(), end="")
