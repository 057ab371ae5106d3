"""Ctrl-C and debug runs: one line and exit code 3, never a traceback the user did not ask for, and
nothing half-built left in the workspace."""

import sys

import pytest
from typer.testing import CliRunner

from calibra.cli import entry
from calibra.cli.main import app


class _InterruptImport:
    """A meta-path finder that raises KeyboardInterrupt on importing one module (Ctrl-C while
    the command is still importing)."""

    def __init__(self, name):
        self.name = name

    def find_spec(self, name, path=None, target=None):
        if name == self.name:
            raise KeyboardInterrupt
        return None


def test_ctrl_c_while_importing_is_one_line(monkeypatch, capsys):
    monkeypatch.delitem(sys.modules, "calibra.cli.main")
    monkeypatch.setattr(sys, "meta_path", [_InterruptImport("calibra.cli.main"), *sys.meta_path])
    with pytest.raises(SystemExit) as stop:
        entry.run()
    assert stop.value.code == 3
    assert capsys.readouterr().err == entry.INTERRUPTED


def test_ctrl_c_while_materialising_leaves_no_temporary_database(make_dataset, home, monkeypatch):
    from calibra.engine import open as engine_open

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(engine_open, "materialise", interrupted)
    result = CliRunner().invoke(app, ["audit", str(make_dataset(n_episodes=3))])
    assert result.exit_code == 3 and "Interrupted" in result.stderr
    folder = next((home / "datasets").iterdir())
    assert not [p.name for p in folder.iterdir() if p.name.startswith(".calibra.duckdb")]


def test_debug_shows_the_traceback_and_keeps_exit_code_3(tmp_path, monkeypatch):
    monkeypatch.setenv("CALIBRA_DEBUG", "1")
    result = CliRunner().invoke(app, ["audit", str(tmp_path / "missing")])
    assert result.exit_code == 3
    assert "Traceback" in result.stderr and "no such file or folder" in result.stderr


def test_brackets_in_a_message_are_printed(monkeypatch, tmp_path):
    from calibra.adapters import hdf5

    def missing():
        raise hdf5.CalibraError("reading HDF5 needs h5py: pip install 'calibra-robotics[hdf5]'")

    monkeypatch.setattr(hdf5, "_h5py", missing)
    path = tmp_path / "demo.hdf5"
    path.write_bytes(b"\x89HDF\r\n\x1a\n" + b"\0" * 64)
    result = CliRunner().invoke(app, ["land", str(path)])
    assert result.exit_code == 3
    assert "pip install 'calibra-robotics[hdf5]'" in result.stderr
