"""Picks the adapter for a source. Built-in adapters register exactly as a plugin would."""

import inspect
from dataclasses import dataclass
from pathlib import Path

from calibra.adapters import hdf5, hub, lerobot, mcap_bags, rlds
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

    def land(self, steps_dir: Path, action_key=None, state_key=None, on_step=None, mapper=None,
             **options) -> Landing:
        """Land with the adapter; ``options`` are its format-specific ones (None values are unset).
        ``mapper`` (the Ray engine) goes to an adapter that can shard its per-file work (every built-in one)."""
        given = {k: v for k, v in options.items() if v is not None}
        foreign = sorted(set(given) - set(self.adapter.OPTIONS))
        if foreign:
            flags = ", ".join("--" + k.replace("_", "-") for k in foreign)
            raise BadInput(self.source, f"is a {self.adapter.NAME} source: {flags} does not apply to it")
        if mapper is not None and "mapper" in inspect.signature(self.adapter.land).parameters:
            given["mapper"] = mapper
        landing = self.adapter.land(self.root, self.source, steps_dir=steps_dir, action_key=action_key,
                                    state_key=state_key, on_step=on_step, **given)
        landing.revision = self.revision
        return landing


ADAPTERS = [lerobot, hdf5, rlds, mcap_bags]


def names() -> list[str]:
    return [a.NAME for a in ADAPTERS]


def register_adapter(module) -> None:
    """Add an adapter: a module (or object) with NAME, OPTIONS, detect(path), fingerprint(path), land(...)."""
    if module not in ADAPTERS:
        ADAPTERS.insert(0, module)


def _by_name(name: str, source: str):
    for adapter in ADAPTERS:
        if adapter.NAME == name:
            return adapter
    raise BadInput(source, f"--format {name} is not a format Calibra reads (formats: {', '.join(names())})")


def resolve(source: str, format: str | None = None) -> Resolved:
    """Find the adapter for ``source`` (``format`` forces one); download Hub datasets first. Raises BadInput."""
    source = str(source)
    hub_id = hub.parse_hub_id(source)
    if hub_id is not None:
        repo_id, revision = hub_id
        root, commit = hub.download(source, repo_id, revision)
        return Resolved(source, f"hub:{repo_id}", root, lerobot, revision=commit)
    path = Path(source).expanduser()
    if not path.exists():
        raise BadInput(source, "no such file or folder")
    resolved = path.resolve()
    if format is not None:
        adapter = _by_name(format, source)
        if not adapter.detect(path):
            raise BadInput(source, f"is not a {format} source")
        return Resolved(source, str(resolved), resolved, adapter)
    if lerobot.detect(path):  # a LeRobot folder's meta/info.json says what it is, whatever else lies in it
        return Resolved(source, str(resolved), resolved, lerobot)
    found = [a for a in ADAPTERS if a is not lerobot and a.detect(path)]
    if len(found) > 1:
        raise BadInput(source, f"holds files of several formats ({', '.join(a.NAME for a in found)}): "
                               "choose one with --format")
    if found:
        return Resolved(source, str(resolved), resolved, found[0])
    if path.is_dir():
        raise BadInput(source, "is not a dataset Calibra can read (no meta/info.json, HDF5, TFDS features.json "
                               "or MCAP file in it)")
    raise BadInput(source, f"unknown format '{path.suffix or path.name}' (formats: {', '.join(names())})")
