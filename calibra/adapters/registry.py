"""Picks the adapter for a source. Built-in adapters register exactly as a plugin would."""

from dataclasses import dataclass
from pathlib import Path

from calibra.adapters import hub, lerobot
from calibra.adapters.base import Landing
from calibra.errors import BadInput


@dataclass
class Resolved:
    """A source made local: the folder to read, its identity, and the adapter that reads it."""

    source: str
    identity: str  # what the workspace folder is keyed by: a resolved path or hub:<repo>
    root: Path
    adapter: object
    revision: str | None = None

    def fingerprint(self) -> str:
        return self.adapter.fingerprint(self.root) + (self.revision or "")

    def land(self, **options) -> Landing:
        landing = self.adapter.land(self.root, self.source, **options)
        landing.revision = self.revision
        return landing


ADAPTERS = [lerobot]


def register_adapter(module) -> None:
    """Add an adapter: a module (or object) with NAME, detect(path), fingerprint(path), land(...)."""
    if module not in ADAPTERS:
        ADAPTERS.insert(0, module)


def resolve(source: str) -> Resolved:
    """Find the adapter for ``source``; download Hub datasets first. Raises BadInput."""
    source = str(source)
    hub_id = hub.parse_hub_id(source)
    if hub_id is not None:
        repo_id, revision = hub_id
        root, commit = hub.download(source, repo_id, revision)
        return Resolved(source, f"hub:{repo_id}", root, lerobot, revision=commit)
    path = Path(source).expanduser()
    if not path.exists():
        raise BadInput(source, "no such file or folder")
    for adapter in ADAPTERS:
        if adapter.detect(path):
            return Resolved(source, str(path.resolve()), path.resolve(), adapter)
    if path.is_dir():
        raise BadInput(source, "is not a dataset Calibra can read (no meta/info.json: not a LeRobot dataset)")
    raise BadInput(source, f"unknown format '{path.suffix or path.name}'")
