"""calibra init / run / history on generated datasets: the project file's errors name the key,
a run is recorded whole or not at all, two runs at once are both recorded, and the history
views appear in every catalog."""

import json
import subprocess
import sys
import threading

import pytest
from typer.testing import CliRunner

from calibra.cli.main import app
from calibra.project import checks, config
from calibra.project import run as project_run


def _invoke(*args):
    return CliRunner().invoke(app, [str(a) for a in args])


@pytest.fixture
def project(tmp_path, make_dataset):
    """A project of two generated datasets, made by `calibra init`."""
    a, b = make_dataset(n_episodes=6, name="arm_a"), make_dataset(n_episodes=6, name="arm_b", seed=1)
    folder = tmp_path / "lab"
    folder.mkdir()
    result = _invoke("init", folder, "--dataset", f"a={a}", "--dataset", f"b={b}")
    assert result.exit_code == 0, result.output
    return folder


def _runs(folder):
    runs = folder / ".calibra" / "history" / "runs"
    return sorted(p.name for p in runs.iterdir()) if runs.is_dir() else []


def test_init_makes_a_project_that_runs(project):
    result = _invoke("run", project, "--json")
    assert result.exit_code in (0, 1), result.output
    report = json.loads(result.stdout)
    assert [d["name"] for d in report["datasets"]] == ["a", "b"]
    kinds = {r["kind"] for d in report["datasets"] for r in d["results"]}
    assert kinds == {"metric", "change", "sql"}
    assert _runs(project) == [report["run_id"]]


@pytest.mark.parametrize("text, key", [
    ("datasets:\n  a: {source: nowhere}\n", "datasets.a.source"),
    ("datasets:\n  a: {source: .}\nchecks:\n  - check: dropout_rate <<< 2\n", "checks[0].check"),
    ("datasets:\n  a: {source: .}\nchecks:\n  - check: not_a_metric < 2\n", "checks[0].check"),
    ("datasets:\n  a: {source: .}\nchecks:\n  - {check: score > 5, severity: fatal}\n", "checks[0].severity"),
    ("datasets:\n  a: {source: .}\nchecks:\n  - change: weather\n", "checks[0].change"),
    ("datasets:\n  a: {source: ., options: {fps: fast}}\n", "datasets.a.options.fps"),
    ("datasets:\n  a: {source: ., colour: red}\n", "datasets.a.colour"),
    ("dataset:\n  a: {source: .}\n", "dataset"),
    ("datasets: [\n", "line"),
    ("datasets:\n  a: {source: ., policy: actt}\n", "datasets.a.policy"),
    ("datasets:\n  a: {source: ., control_mode: torque}\n", "datasets.a.control_mode"),
    ("datasets:\n  a: {source: ., reference: nosuchref}\n", "datasets.a.reference"),
    ("datasets:\n  a: {source: .}\nchecks:\n  - check: ldlj <= reference.p90\n", "checks[0].check"),
    ("datasets:\n  a: {source: .}\nsql_checks: nofolder\n", "sql_checks"),
])
def test_a_bad_project_file_is_one_line_naming_the_key(tmp_path, text, key):
    (tmp_path / "calibra.yml").write_text(text)
    result = _invoke("run", tmp_path)
    assert result.exit_code == 3, result.output
    line = result.stderr.strip()
    assert "\n" not in line and key in line and "calibra.yml" in line


def test_metric_check_grammar():
    c = checks.parse_metric_check("p90(jerk_spike_rate) <= reference.p90")
    assert (c.subject, c.statistic, c.op, c.reference) == ("jerk_spike_rate", "p90", "<=", "p90")
    assert checks.parse_metric_check("verdict != NOT CERTIFIED").verdict == "NOT_CERTIFIED"
    assert checks.parse_metric_check("score >= 75").statistic is None
    for bad in ("verdict < CERTIFIED", "p99(ldlj) < 1", "score >= reference.p90", "ldlj < soon"):
        with pytest.raises(ValueError):
            checks.parse_metric_check(bad)


def test_an_interrupted_run_records_nothing_and_the_next_is_whole(project, monkeypatch):
    real = project_run._run_one
    calls = {"n": 0}

    def interrupted(*args, **kwargs):
        calls["n"] += 1
        if calls["n"] == 2:
            raise KeyboardInterrupt
        return real(*args, **kwargs)

    monkeypatch.setattr(project_run, "_run_one", interrupted)
    assert _invoke("run", project).exit_code == 3
    assert _runs(project) == []
    history = project / ".calibra" / "history"
    assert not history.exists() or not [p for p in history.iterdir() if p.name.startswith(".")]
    monkeypatch.setattr(project_run, "_run_one", real)
    report = json.loads(_invoke("run", project, "--json").stdout)
    assert _runs(project) == [report["run_id"]] and len(report["datasets"]) == 2


def test_two_runs_at_once_are_both_recorded(project):
    assert _invoke("run", project).exit_code in (0, 1)  # landed and materialised once
    results = []

    def one():
        p = subprocess.run([sys.executable, "-m", "calibra", "run", str(project), "--json"], capture_output=True,
                           text=True)
        results.append(p)

    threads = [threading.Thread(target=one) for _ in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert all(p.returncode in (0, 1) for p in results), [p.stderr for p in results]
    ids = {json.loads(p.stdout)["run_id"] for p in results}
    assert len(ids) == 2 and ids <= set(_runs(project)) and len(_runs(project)) == 3
    history = _invoke("history", "a", "--project", project, "--json")
    assert json.loads(history.stdout)["metrics"][0]["runs"] == 3


def test_history_views_in_every_catalog_and_the_trend(project):
    assert _invoke("run", project).exit_code in (0, 1)
    assert _invoke("run", project).exit_code in (0, 1)
    spec = config.load(project)
    query = _invoke("query", spec.datasets["a"].source, "SELECT count(DISTINCT run_id) AS runs FROM audit_runs",
                    "--workspace", project / ".calibra", "--format", "json")
    assert query.exit_code == 0, query.output
    assert json.loads(query.stdout) == [{"runs": 2}]
    shown = _invoke("history", "a", "--project", project)
    assert shown.exit_code == 0 and "jitter_cv" in shown.stdout and "2 runs" in shown.stdout
    assert _invoke("history", "a", "--project", project, "--since", "soon").exit_code == 3
    missing = _invoke("history", "zzz", "--project", project)
    assert missing.exit_code == 3 and "no recorded run" in missing.stderr
    later = _invoke("history", "a", "--project", project, "--since", "2999-01-01", "--json")
    assert json.loads(later.stdout)["runs"] == []


def test_fail_on_warn_fails_on_warnings(project, tmp_path):
    text = (project / "calibra.yml").read_text().replace("  - check: score >= 60\n    severity: warn",
                                                         "  - check: score >= 101\n    severity: warn")
    (project / "calibra.yml").write_text(text)
    assert _invoke("run", project, "--fail-on", "error", "--select", "a").exit_code == 0
    junit = tmp_path / "r.xml"
    assert _invoke("run", project, "--fail-on", "warn", "--select", "a", "--junit-xml", junit).exit_code == 1
    assert 'name="score &gt;= 101"' in junit.read_text() and "<failure" in junit.read_text()
    assert _invoke("run", project, "--select", "nope").exit_code == 3


def test_the_html_report_draws_the_history(project, tmp_path):
    assert _invoke("run", project).exit_code in (0, 1)
    assert _invoke("run", project).exit_code in (0, 1)
    spec = config.load(project)
    html = tmp_path / "a.html"
    result = _invoke("audit", spec.datasets["a"].source, "--workspace", project / ".calibra", "--html-out", html)
    assert result.exit_code in (0, 1), result.output
    page = html.read_text()
    assert 'id="history"' in page and 'data-metric="jitter_cv"' in page and "2 runs" in page


def test_two_sql_checks_and_a_name_selected_twice(project):
    (project / "checks" / "second.sql").write_text("-- name: every_episode\n-- severity: warn\n"
                                                  "SELECT episode_index FROM episodes\n")
    result = _invoke("run", project, "--select", "a", "--select", "a", "--json")
    assert result.exit_code in (0, 1), result.output
    (d,) = json.loads(result.stdout)["datasets"]  # a name given twice runs once
    sql = {r["check"]: r for r in d["results"] if r["kind"] == "sql"}
    assert set(sql) == {"no_false_starts", "every_episode"} and sql["every_episode"]["failing_rows"] == 6


def test_a_sql_check_for_a_dataset_the_project_lacks_is_bad_input(project):
    (project / "checks" / "other.sql").write_text("-- datasets: nosuch\nSELECT 1\n")
    result = _invoke("run", project)
    assert result.exit_code == 3 and "nosuch" in result.stderr and "other.sql" in result.stderr


def test_history_reads_the_projects_workspace_whatever_calibra_home_says(project, monkeypatch, tmp_path):
    assert _invoke("run", project).exit_code in (0, 1)
    monkeypatch.chdir(project)
    monkeypatch.setenv("CALIBRA_HOME", str(tmp_path / "elsewhere"))
    shown = _invoke("history", "a")
    assert shown.exit_code == 0, shown.output
    assert "1 runs" in shown.stdout


def test_the_run_table_is_whole_in_a_pipe(project):
    result = _invoke("run", project)
    assert "…" not in result.stdout.split("all checks")[0].split("checks failed")[0]


def test_a_datasets_control_mode_reaches_its_score(tmp_path, make_dataset):
    # Velocity commands read through the velocity curves: the run's score is the one `calibra
    # score --control-mode velocity` gives, not the position one.
    import calibra

    root = make_dataset(n_episodes=8, defects={"jerk_spikes": 0.5}, seed=2, name="spiky")
    folder = tmp_path / "lab"
    folder.mkdir()
    assert _invoke("init", folder, "--dataset", f"a={root}").exit_code == 0
    text = (folder / "calibra.yml").read_text()
    (folder / "calibra.yml").write_text(text.replace(f"source: {root}", f"source: {root}\n    control_mode: velocity"))
    report = json.loads(_invoke("run", folder, "--json").stdout)
    got = next(r["value"] for r in report["datasets"][0]["results"] if r["check"] == "score >= 60")
    with calibra.open(str(root), workspace=folder / ".calibra") as ds:
        velocity, position = ds.score(control_mode="velocity")["score"], ds.score()["score"]
    assert velocity != position and got == velocity
