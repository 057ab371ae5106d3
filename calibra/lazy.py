"""numpy and pyarrow, imported where they are first used rather than where they are named.

A warm command (an audit whose metrics are already materialised) reads its answer from DuckDB
and converts no array, yet importing numpy and pyarrow cost it about 0.16 s of its 0.5 s. So
calibra's modules name them through here: ``from calibra.lazy import np, pa, pq``, and only the
work that touches an array pays for the import. Metric files in macros/ import numpy as usual:
the registry reads their headers without running them (calibra.engine.macros).
"""

import importlib
from types import ModuleType


class Deferred:
    """Stands for the module ``name``, importing it when one of its attributes is first read."""

    __slots__ = ("_name", "_module")

    def __init__(self, name: str):
        self._name = name
        self._module: ModuleType | None = None

    def __getattr__(self, attribute: str):
        if self._module is None:
            self._module = importlib.import_module(self._name)
        return getattr(self._module, attribute)

    def __repr__(self) -> str:
        return f"<{self._name}, {'imported' if self._module is not None else 'imported on first use'}>"


np = Deferred("numpy")
pa = Deferred("pyarrow")
pq = Deferred("pyarrow.parquet")
pc = Deferred("pyarrow.compute")
