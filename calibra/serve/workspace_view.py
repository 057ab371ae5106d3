"""What the server reads: the workspace's landed datasets, each opened once, read-only and
sandboxed, reopened when it is landed again; report results cached until then.

A request works on a cursor of the dataset's connection (DuckDB connections are not shared
between threads); the reports are the library's own (calibra.dataset.Dataset), so the API
answers exactly what the CLI's ``--json`` prints.
"""

import json
import threading
from collections import OrderedDict
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

import duckdb

from calibra.dataset import Dataset
from calibra.engine import workspace as ws
from calibra.engine.open import Catalog
from calibra.errors import UnknownDataset
from calibra.serve import readonly_sql

CACHE_ENTRIES = 256


@dataclass
class Opened:
    folder: Path
    info: dict
    stamp: int  # dataset.json's mtime: a new landing rewrites it
    con: duckdb.DuckDBPyConnection
    lock: threading.Lock = field(default_factory=threading.Lock)


class WorkspaceView:
    def __init__(self, home: Path):
        self.home = Path(home)
        self._opened: dict[str, Opened] = {}
        self._lock = threading.Lock()
        self._cache: OrderedDict = OrderedDict()
        self._retired: list[duckdb.DuckDBPyConnection] = []

    def names(self) -> list[str]:
        return [p.name for p in ws.landed_folders(self.home)]

    def _stamp(self, folder: Path) -> int:
        return (folder / ws.DATASET_JSON).stat().st_mtime_ns

    def opened(self, name: str) -> Opened:
        """The dataset ``name`` (a folder of the workspace, never a path), opened or reopened."""
        folder = self.home / ws.DATASETS_DIR / name
        # A plain folder name, and landed (the workspace is not listed on every request)
        if Path(name).name != name or name in ("", ".", "..") or not ws.is_landed(folder):
            raise UnknownDataset(f"no dataset named '{name}' is landed in this workspace (see /api/v1/datasets)")
        with self._lock:
            current = self._opened.get(name)
            stamp = self._stamp(folder)
            if current is None or current.stamp != stamp:
                if current is not None:
                    self._retire(current.con)
                info = json.loads((folder / ws.DATASET_JSON).read_text())
                con = readonly_sql.sandboxed(str(folder / ws.CATALOG_DB), folder, info)
                current = self._opened[name] = Opened(folder, info, stamp, con)
            return current

    @contextmanager
    def dataset(self, name: str, opened: Opened | None = None):
        """A Dataset over a fresh cursor of ``name``'s sandboxed connection, for one request."""
        opened = opened or self.opened(name)
        with opened.lock:  # the connection refuses a second call while one makes a cursor
            cursor = opened.con.cursor()
        try:
            yield Dataset(Catalog(opened.folder, opened.info, cursor, True)), cursor
        finally:
            cursor.close()

    def cached(self, name: str, key: tuple, compute):
        """``compute(dataset)`` for ``name``, remembered until the dataset is landed again."""
        opened = self.opened(name)
        full = (name, opened.stamp, *key)
        with self._lock:
            if full in self._cache:
                self._cache.move_to_end(full)
                return self._cache[full]
        with self.dataset(name, opened) as (ds, _):
            value = compute(ds)
        with self._lock:
            self._cache[full] = value
            while len(self._cache) > CACHE_ENTRIES:
                self._cache.popitem(last=False)
        return value

    def _retire(self, con: duckdb.DuckDBPyConnection) -> None:
        """Close a replaced connection, or keep it until shutdown while a request's cursor still runs on it."""
        try:
            con.close()
        except duckdb.Error:
            self._retired.append(con)

    def close(self) -> None:
        with self._lock:
            for con in [*(o.con for o in self._opened.values()), *self._retired]:
                try:
                    con.close()
                except duckdb.Error:
                    pass
            self._opened.clear()
            self._retired.clear()
