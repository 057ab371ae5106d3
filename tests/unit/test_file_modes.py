"""Files and folders calibra writes take the modes the umask allows (0644 / 0755 under umask 022),
not the 0600 of a temporary name renamed into place."""

import os
import stat

import pytest
from typer.testing import CliRunner

from calibra.cli.main import app
from calibra.engine import workspace as ws


@pytest.fixture
def umask_022():
    old = os.umask(0o022)
    yield
    os.umask(old)


def _mode(path) -> int:
    return stat.S_IMODE(os.stat(path).st_mode)


def test_everything_written_is_readable_by_others(make_dataset, tmp_path, home, umask_022):
    assert ws.umask() == 0o022
    root = make_dataset(n_episodes=4)
    html, coreset, card = tmp_path / "audit.html", tmp_path / "coreset.json", tmp_path / "card.md"
    assert CliRunner().invoke(app, ["audit", str(root), "--html-out", str(html)]).exit_code in (0, 1)
    assert CliRunner().invoke(app, ["prune", str(root), "--out", str(coreset)]).exit_code == 0
    assert CliRunner().invoke(app, ["card", str(root), "--out", str(card)]).exit_code == 0
    for path in (html, coreset, card):
        assert _mode(path) == 0o644, path
    written = [p for p in (home / "datasets").rglob("*")]
    assert written
    for path in written:
        assert _mode(path) == (0o755 if path.is_dir() else 0o644), path
