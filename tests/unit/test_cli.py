"""The CLI end to end with CliRunner: every command, output formats, exit codes, bad input.

Output contracts: --json prints one JSON document on stdout; errors print one line starting with
'Error:' on stderr and exit 3, with no traceback; nothing half-written stays in the workspace.
"""

import json

import pytest
from typer.testing import CliRunner

from calibra import __version__
from calibra.cli.main import _with_default_command, app

runner = CliRunner()


def invoke(*args, input=None):
    return runner.invoke(app, _with_default_command([str(a) for a in args]), input=input)


def test_version_and_help_list_every_command():
    assert invoke("--version").stdout.strip() == f"calibra {__version__}"
    result = invoke("--help")
    assert result.exit_code == 0
    for command in app.registered_commands:
        assert command.name in result.stdout
        assert (command.callback.__doc__ or "").strip(), f"{command.name} has no help text"
        assert "Example:" in command.callback.__doc__, f"{command.name} help has no example"


def test_demo_builds_audits_and_names_planted_timing_defects(home):
    result = invoke("demo", "--episodes", 30, "--frames", 120, "--json")
    assert result.exit_code == 0, result.stderr
    report = json.loads(result.stdout)
    assert report["dataset"]["n_episodes"] == 30
    recall = {r["defect"]: r for r in report["planted_defects"]}
    assert recall["dropped_frames"]["flagged"] == recall["dropped_frames"]["planted"] > 0
    assert recall["timestamp_jitter"]["flagged"] == recall["timestamp_jitter"]["planted"] > 0
    assert (home / "demo" / "calibra_demo-episodes30-frames120" / "meta" / "info.json").exists()


def test_audit_json_and_default_command(make_dataset):
    root = make_dataset()
    explicit = invoke("audit", root, "--json")
    implicit = invoke(root, "--json")
    assert explicit.exit_code == implicit.exit_code == 0
    a, b = json.loads(explicit.stdout), json.loads(implicit.stdout)
    assert a["metrics"] == b["metrics"]
    assert {m["metric"] for m in a["metrics"]} >= {"n_frames", "jitter_cv", "dropout_rate"}
    for m in a["metrics"]:
        if m["n_episodes"] == 0:  # defined on no episode here (no camera timestamps; action and state
            # of equal widths): NULL, not 0
            assert m["mean"] is None and m["metric"] in ("camera_lag_std", "command_offset")
        else:
            assert m["ci_low"] <= m["mean"] <= m["ci_high"]
    assert b["materialisation"]["computed_episodes"] == 0  # the second run reused everything
    text = invoke(root)
    assert text.exit_code == 0 and "jitter_cv" in text.stdout and "95% interval" in text.stdout


def test_query_formats(make_dataset, tmp_path):
    root = make_dataset(n_episodes=5)
    sql = "SELECT episode_index, n_frames FROM episode_metrics ORDER BY 1"
    as_json = json.loads(invoke("query", root, sql, "--format", "json").stdout)
    assert [r["episode_index"] for r in as_json] == [0, 1, 2, 3, 4]
    as_csv = invoke("query", root, sql, "--format", "csv").stdout.splitlines()
    assert as_csv[0] == "episode_index,n_frames" and len(as_csv) == 6
    out = tmp_path / "m.parquet"
    assert invoke("query", root, sql, "--format", "parquet", "--out", out).exit_code == 0
    import pyarrow.parquet as pq

    assert pq.read_table(out).num_rows == 5
    table = invoke("query", root, "SELECT count(*) AS n FROM steps")
    assert table.exit_code == 0 and "n" in table.stdout
    stdin = invoke("query", root, "-", "--format", "json", input="SELECT 41 + 1 AS answer")
    assert json.loads(stdin.stdout) == [{"answer": 42}]
    bound = invoke("query", root, "SELECT n_frames FROM episodes WHERE episode_index = $e::INT",
                   "-p", "e=2", "-f", "json")
    assert len(json.loads(bound.stdout)) == 1


def test_query_all_adds_a_dataset_column(make_dataset):
    a, b = make_dataset(n_episodes=3), make_dataset(n_episodes=4)
    invoke("land", a)
    invoke("land", b)
    rows = json.loads(invoke("query", "--all", "SELECT count(*) AS n FROM episodes", "-f", "json").stdout)
    assert sorted(r["n"] for r in rows) == [3, 4]
    assert all(r["dataset"].startswith("dataset_") for r in rows)


def _assert_one_line_error(result, *needles):
    assert result.exit_code == 3, result.stdout + result.stderr
    lines = [line for line in result.stderr.strip().splitlines() if line.strip()]
    text = " ".join(lines)
    assert lines[0].startswith("Error:")
    assert "Traceback" not in result.stderr + result.stdout
    for needle in needles:
        assert needle in text, text


def test_sql_error_is_duckdbs_message_and_exit_3(make_dataset):
    root = make_dataset(n_episodes=3)
    _assert_one_line_error(invoke("query", root, "SELECT nope FROM episode_metrics"), "nope")


def test_missing_path(tmp_path):
    _assert_one_line_error(invoke("audit", tmp_path / "absent"), "absent", "no such file")


def test_folder_that_is_not_a_dataset(tmp_path, home):
    (tmp_path / "empty").mkdir()
    _assert_one_line_error(invoke("audit", tmp_path / "empty"), "empty", "not a dataset")
    assert not (home / "datasets").exists() or not any((home / "datasets").iterdir())


def test_dataset_without_actions(make_dataset, home):
    import pyarrow.parquet as pq

    root = make_dataset(n_episodes=3)
    for f in root.rglob("*.parquet"):
        t = pq.read_table(f)
        pq.write_table(t.drop_columns(["action"]), f)
    _assert_one_line_error(invoke("audit", root), str(root), "no action column", "--action-key")
    assert not list(home.glob("datasets/*/dataset.json"))


def test_hub_id_without_cache_while_offline(home):
    _assert_one_line_error(invoke("audit", "lerobot/not_cached_anywhere"), "lerobot/not_cached_anywhere",
                           "not in the Hugging Face cache")
    assert not list(home.glob("datasets/*"))


def test_action_key_option(make_dataset):
    root = make_dataset(n_episodes=3)
    result = invoke("audit", root, "--action-key", "observation.state", "--json")
    assert json.loads(result.stdout)["dataset"]["action_key"] == "observation.state"
    _assert_one_line_error(invoke("audit", root, "--action-key", "nope"), "nope")


def test_bad_format_flag_names_the_option(make_dataset):
    result = invoke("query", make_dataset(n_episodes=3), "SELECT 1", "--format", "xml")
    assert result.exit_code == 3 and "--format" in result.output


@pytest.mark.parametrize("command", ["audit", "land"])
def test_interrupted_catalog_build_leaves_nothing_that_looks_finished(make_dataset, home, monkeypatch, command):
    from calibra.engine import open as engine_open

    def boom(*a, **k):
        raise RuntimeError("disk full")

    root = make_dataset(n_episodes=3)
    with monkeypatch.context() as patched:
        patched.setattr(engine_open, "materialise", boom)
        result = invoke(command, root)
    assert result.exit_code == 3 and "disk full" in result.stderr
    folder = next(home.glob("datasets/*"))
    assert not (folder / "calibra.duckdb").exists()
    assert not list(folder.glob(".*tmp*"))
    assert invoke(command, root).exit_code == 0  # and the next run finishes the job
    assert (folder / "calibra.duckdb").exists()


def test_readme_documents_every_command_and_starts_with_the_two_setup_commands():
    from pathlib import Path

    readme = (Path(__file__).resolve().parents[2] / "README.md").read_text()
    head = "\n".join(readme.splitlines()[:12])
    assert "calibra demo" in head and "pytest" in head
    for command in app.registered_commands:
        assert f"calibra {command.name}" in readme, f"README does not document `calibra {command.name}`"


def test_the_console_command_exits_3_on_a_usage_error():
    """1 and 2 are verdicts (certify, score): a mistyped flag must not read as one."""
    import subprocess
    import sys

    p = subprocess.run([sys.executable, "-m", "calibra", "audit", "--no-such-flag"], capture_output=True, text=True)
    assert p.returncode == 3 and "No such option" in p.stderr


def test_a_demo_with_other_options_is_another_dataset(home):
    from calibra.synth.demo import build_demo

    default = build_demo(home, 6, 40)  # small, for speed: still a demo of its own options
    other = build_demo(home, 5, 40)
    assert default != other and default.is_dir() and other.is_dir()
    assert (default / "calibra_demo.json").read_text() != (other / "calibra_demo.json").read_text()
    assert build_demo(home, 6, 40) == default  # the same options reuse their folder


def test_demo_never_replaces_a_folder_it_did_not_write(tmp_path):
    from calibra.errors import BadInput
    from calibra.synth.demo import build_demo

    mine = tmp_path / "my_data"
    mine.mkdir()
    (mine / "notes.txt").write_text("keep me")
    with pytest.raises(BadInput):
        build_demo(tmp_path, 5, 40, out=mine)
    assert (mine / "notes.txt").read_text() == "keep me"
