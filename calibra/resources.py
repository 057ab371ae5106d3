"""Where the shipped data folders (sql/, macros/, references/, claims/) are found.

In a wheel they sit inside the package as ``calibra/_data/<name>``; in an editable install or a
checkout they are the folders at the repository root.
"""

from functools import cache
from pathlib import Path

_PACKAGE = Path(__file__).resolve().parent


@cache
def data_dir(name: str) -> Path:
    """The folder holding one kind of shipped data: 'sql', 'macros', 'references' or 'claims'."""
    for candidate in (_PACKAGE / "_data" / name, _PACKAGE.parent / name):
        if candidate.is_dir():
            return candidate
    raise FileNotFoundError(f"calibra is installed without its {name}/ folder (looked beside {_PACKAGE})")
