"""Every shell example in README.md runs as written (with ../shared/data where the README says it),
in one workspace and in order, as a new user would paste them: no example is bad input (exit 3)
or a traceback. Examples that need the network (a Hub ID) or another program (duckdb's shell)
are the ones left out, by rule, not by name. The Python example runs too."""

import re
import shlex
from pathlib import Path

import pytest
from typer.testing import CliRunner

from calibra.adapters.hub import parse_hub_id
from calibra.cli.main import COMMANDS, app
from tests.conftest import NO_SHARED_DATA, SHARED_DATA

pytestmark = pytest.mark.integration
README = Path(__file__).resolve().parents[2] / "README.md"


def _blocks(language: str) -> list[str]:
    return re.findall(rf"```{language}\n(.*?)```", README.read_text(), re.S)


def _commands() -> list[list[str]]:
    """Each `calibra …` command of the bash blocks (continuation lines joined, `a && calibra b`
    split), with ../shared/data made absolute."""
    found = []
    for block in _blocks("bash"):
        for line in block.replace("\\\n", " ").splitlines():
            for part in line.split("&&"):
                part = part.strip()
                if part.startswith("calibra "):
                    part = part.replace("../shared/data", str(SHARED_DATA))
                    found.append(shlex.split(part)[1:])
    return found


def _needs_the_network(args: list[str]) -> bool:
    positional = [a for a in args[1:] if not a.startswith("-")]
    return bool(positional) and parse_hub_id(positional[0]) is not None and not Path(positional[0]).exists()


def test_the_readme_has_examples_to_run():
    commands = _commands()
    assert len(commands) >= 10 and {c[0] for c in commands} >= {"demo", "audit", "query", "prune", "certify"}
    assert all(c[0] in COMMANDS for c in commands)


@pytest.mark.skipif(not SHARED_DATA.is_dir(), reason=NO_SHARED_DATA)
def test_every_shell_example_runs_as_written(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # examples that write (coreset.json) write here
    ran = []
    for args in _commands():
        if _needs_the_network(args):
            continue
        result = CliRunner().invoke(app, args)
        assert result.exit_code in (0, 1, 2), f"calibra {shlex.join(args)}: {result.output[-800:]}"
        assert "Traceback" not in result.output, f"calibra {shlex.join(args)}"
        ran.append((args[0], result.exit_code))
    assert ("certify", 2) in ran  # the README says the failed demonstrations are NOT CERTIFIED
    assert (tmp_path / "coreset.json").exists()


@pytest.mark.skipif(not SHARED_DATA.is_dir(), reason=NO_SHARED_DATA)
def test_the_python_example_runs(monkeypatch):
    (code,) = _blocks("python")
    monkeypatch.chdir(README.parent)  # the repository root: ../shared/data is beside it
    namespace: dict = {}
    exec(compile(code, "README.md", "exec"), namespace)  # noqa: S102 - the README's own example
    assert namespace["ds"].info["n_episodes"] == 4
