"""Every flag is checked before any work: a bad value is one line and exit code 3, and nothing
is landed, materialised or overwritten."""

import pytest
from typer.testing import CliRunner

from calibra.cli.main import app


def _run(*args):
    return CliRunner().invoke(app, [str(a) for a in args])


def _one_line_error(result, *words):
    assert result.exit_code == 3, result.output
    assert "Traceback" not in result.output
    line = result.stderr.strip()
    assert "\n" not in line
    for word in words:
        assert word in line
    return line


@pytest.mark.parametrize("value", ["0", "-5", "nan", "inf"])
def test_fps_must_be_positive(make_dataset, home, value):
    root = make_dataset(n_episodes=2)
    _one_line_error(_run("audit", root, "--fps", value), "--fps")
    assert not (home / "datasets").exists()  # checked before landing


def test_gripper_dims_must_exist(make_dataset, home):
    root = make_dataset(n_episodes=2, dim=6)
    _one_line_error(_run("audit", root, "--gripper-dims", "99"), "--gripper-dims 99", "6 dimensions")
    _one_line_error(_run("audit", root, "--gripper-dims", "-1"), "--gripper-dims")
    assert not (home / "datasets").exists() or not any((home / "datasets").iterdir())


@pytest.mark.parametrize("flags, words", [
    (["--keep", "0"], ["--keep"]),
    (["--keep", "1.5"], ["--keep"]),
    (["--strategy", "best"], ["best", "strategy"]),
    (["--export-version", "v9", "--export", "OUT"], ["v9", "export version"]),
])
def test_prune_flags_are_checked_before_landing(make_dataset, home, tmp_path, flags, words):
    root = make_dataset(n_episodes=2)
    flags = [str(tmp_path / "out") if f == "OUT" else f for f in flags]
    _one_line_error(_run("prune", root, *flags), *words)
    assert not (home / "datasets").exists()


def test_a_bad_export_keeps_the_last_coreset(make_dataset, home, tmp_path):
    root = make_dataset(n_episodes=6)
    assert _run("prune", root, "--keep", "0.5").exit_code == 0
    coreset = next((home / "datasets").glob("*/coreset.parquet"))
    before = coreset.read_bytes()
    busy = tmp_path / "busy"
    busy.mkdir()
    (busy / "mine.txt").write_text("x")
    _one_line_error(_run("prune", root, "--keep", "0.2", "--export", busy), "not empty")
    assert coreset.read_bytes() == before


def test_a_failed_first_landing_leaves_no_folder(tmp_path, home):
    bad = tmp_path / "broken.hdf5"
    bad.write_bytes(b"not an hdf5 file")
    _one_line_error(_run("land", bad), "broken.hdf5")
    assert not (home / "datasets").exists() or not any((home / "datasets").iterdir())
