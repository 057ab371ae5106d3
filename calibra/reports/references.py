"""Reference profiles: what a known dataset's metrics look like, kept as ``references/NAME.json``.

Shipped profiles live in the package's references/ folder; ``calibra profile`` writes new ones to
``$CALIBRA_HOME/references/`` (or ``--out-dir``). A user profile of the same name wins.
"""

import json
import re
from pathlib import Path

from calibra.engine import workspace as ws
from calibra.errors import BadInput
from calibra.resources import data_dir

REFERENCES_DIR = "references"
NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]*$")


def user_dir(workspace=None) -> Path:
    return ws.home(workspace) / REFERENCES_DIR


def _folders(workspace=None) -> list[Path]:
    return [user_dir(workspace), data_dir(REFERENCES_DIR)]


def check_name(name: str) -> str:
    if not NAME.match(name or ""):
        raise BadInput(name, "is not a usable reference name (letters, digits, '_', '-', '.')")
    return name


def shipped() -> dict[str, dict]:
    """name -> profile for the profiles that ship with calibra (what claims are checked against)."""
    return _read([data_dir(REFERENCES_DIR)])


def all_references(workspace=None) -> dict[str, dict]:
    """name -> profile, shipped ones overridden by the user's of the same name."""
    return _read(list(reversed(_folders(workspace))))


def _read(folders: list[Path]) -> dict[str, dict]:
    found: dict[str, dict] = {}
    for folder in folders:
        for path in sorted(folder.glob("*.json")) if folder.is_dir() else []:
            try:
                profile = json.loads(path.read_text())
            except (OSError, json.JSONDecodeError) as exc:
                raise BadInput(path, f"is not a readable reference profile ({exc})") from None
            profile["path"] = str(path)
            found[path.stem] = profile
    return found


def load(name: str, workspace=None) -> dict:
    """The profile called ``name``; an unknown name lists the known ones (BadInput)."""
    known = all_references(workspace)
    if name not in known:
        listing = ", ".join(sorted(known)) or "none: make one with calibra profile"
        raise BadInput(name, f"is not a known reference (known: {listing})")
    return known[name]


def save(profile: dict, out_dir: Path | None = None, workspace=None) -> Path:
    folder = Path(out_dir) if out_dir else user_dir(workspace)
    path = folder / f"{check_name(profile['name'])}.json"
    ws.write_json(path, profile)
    return path
