"""calibra serve's API on generated datasets: every endpoint answers the library's report, the SQL
endpoint can neither write nor read a file nor run forever, bodies and results are bounded."""

import sys
import time

import pytest

fastapi = pytest.importorskip("fastapi", reason="the serve extra is not installed (pip install "
                                                "'calibra-robotics[serve]'; the dev extra has it)")
from fastapi.testclient import TestClient  # noqa: E402

import calibra  # noqa: E402
from calibra.serve import readonly_sql  # noqa: E402
from calibra.serve.app import MAX_BODY_BYTES, create_app  # noqa: E402
from tests.conftest import plant_nan  # noqa: E402


@pytest.fixture
def served(make_dataset, tmp_path):
    home = tmp_path / "ws"
    root = make_dataset(n_episodes=12, defects={"jerk_spikes": 0.25}, seed=5)
    plant_nan(root, episode=2, frame=10, dim=0)
    with calibra.open(root, workspace=home) as ds:
        expected = {"score": ds.score(), "certify": ds.certify(), "n": ds.info["n_episodes"], "name": ds.workspace.name}
    with TestClient(create_app(home, sql_time_limit_s=1.0)) as client:
        yield client, expected, tmp_path


def test_endpoints_answer_the_librarys_reports(served):
    client, expected, _ = served
    listing = client.get("/api/v1/datasets").json()
    assert [d["name"] for d in listing] == [expected["name"]]
    assert listing[0]["score"] == expected["score"]["score"]
    assert listing[0]["verdict"] == expected["certify"]["verdict"] == "NOT CERTIFIED"  # the planted NaN fail it
    name = expected["name"]
    assert client.get(f"/api/v1/datasets/{name}/score").json()["score"] == expected["score"]["score"]
    certificate = client.get(f"/api/v1/datasets/{name}/certify").json()
    assert [f["rule"] for f in certificate["failures"]] == [f["rule"] for f in expected["certify"]["failures"]]
    flags = client.get(f"/api/v1/datasets/{name}/flags", params={"severity": "critical"}).json()
    assert flags and all(f["severity"] == "critical" for f in flags)
    assert any(f["metric"] == "nan_count" for f in flags)
    assert len(client.get(f"/api/v1/datasets/{name}/episodes").json()) == expected["n"]
    page = client.get(f"/api/v1/datasets/{name}/metrics", params={"limit": 5, "offset": 10}).json()
    assert [r["episode_index"] for r in page] == [10, 11]
    trace = client.get(f"/api/v1/datasets/{name}/episodes/3/trace", params={"max_points": 50}).json()
    assert trace["stride"] * (len(trace["frame_index"]) - 1) < trace["n_frames"] <= trace["stride"] * 50
    assert len(trace["action"][0]) == len(trace["state"][0]) > 0
    coreset = client.get(f"/api/v1/datasets/{name}/coreset", params={"keep": 0.5}).json()
    assert 0 < len(coreset["keep_episode_ids"]) <= expected["n"]
    assert client.get(f"/api/v1/datasets/{name}/audit").json()["dataset"]["name"] == name
    assert client.get(f"/api/v1/datasets/{name}/history").json() == []  # no calibra run recorded
    assert client.get(f"/api/v1/datasets/{name}/compare", params={"reference": "lerobot_v30_so101_record_test"}
                      ).status_code == 200
    schema = client.get("/openapi.json").json()
    assert "/api/v1/sql" in schema["paths"] and "/api/v1/datasets/{name}/certify" in schema["paths"]


def test_bad_requests_are_answered_not_crashed(served):
    client, expected, _ = served
    name = expected["name"]
    assert client.get("/api/v1/datasets/../../etc/score").status_code == 404
    missing = client.get("/api/v1/datasets/nope/score")
    assert missing.status_code == 404 and "no dataset named 'nope'" in missing.json()["error"]
    assert client.get(f"/api/v1/datasets/{name}/episodes/999/trace").status_code == 404
    assert client.get(f"/api/v1/datasets/{name}/compare", params={"reference": "nope"}).status_code == 400
    assert client.get(f"/api/v1/datasets/{name}/coreset", params={"keep": 2}).status_code == 422
    for path, query in (("audit", {"policy": "bogus"}), ("certify", {"policy": "bogus"}),
                        ("certify", {"control_mode": "bogus"})):
        answer = client.get(f"/api/v1/datasets/{name}/{path}", params=query)
        assert answer.status_code == 400 and "bogus" in answer.json()["error"]


@pytest.mark.parametrize("sql", [
    "COPY (SELECT 42) TO '{tmp}/out.csv'",
    "COPY episodes TO '{tmp}/out.parquet'",
    "EXPORT DATABASE '{tmp}/export'",
    "ATTACH '{tmp}/other.duckdb' AS other",
    "INSTALL httpfs",
    "LOAD httpfs",
    "SET enable_external_access = true",
    "CREATE TABLE t AS SELECT 1",
    "SELECT * FROM read_csv('/etc/passwd')",
    "SELECT * FROM read_text('/etc/hostname')",
    "SELECT * FROM read_parquet('{tmp}/elsewhere.parquet')",
    "SELECT 1; COPY (SELECT 1) TO '{tmp}/out.csv'",
    "EXPLAIN ANALYZE COPY (SELECT 1 AS x) TO '{tmp}/out.csv'",
    "EXPLAIN SELECT 1",
])
@pytest.mark.parametrize("on_dataset", [True, False])
def test_the_sql_endpoint_neither_writes_nor_reads_files(served, sql, on_dataset):
    client, expected, tmp_path = served
    import pyarrow as pa
    import pyarrow.parquet as pq

    pq.write_table(pa.table({"x": [1]}), tmp_path / "elsewhere.parquet")
    before = sorted(p.name for p in tmp_path.iterdir())
    body = {"sql": sql.format(tmp=tmp_path), "dataset": expected["name"] if on_dataset else None}
    answer = client.post("/api/v1/sql", json=body)
    assert answer.status_code == 400, answer.text
    assert answer.json()["error"]
    assert sorted(p.name for p in tmp_path.iterdir()) == before  # nothing written anywhere
    assert client.post("/api/v1/sql", json={"sql": "SELECT current_setting('enable_external_access') AS e",
                                            "dataset": body["dataset"]}).json()["rows"] == [{"e": False}]


def test_the_sql_endpoint_answers_rows_and_is_bounded(served):
    client, expected, _ = served
    rows = client.post("/api/v1/sql", json={"sql": "SELECT count(*) AS n FROM episode_metrics",
                                            "dataset": expected["name"]}).json()
    assert rows == {"columns": ["n"], "rows": [{"n": expected["n"]}], "n_rows": 1, "truncated": False}
    assert client.post("/api/v1/sql", json={"sql": "SELECT 'nan'::DOUBLE AS x"}).json()["rows"] == [{"x": None}]
    many = client.post("/api/v1/sql", json={"sql": "SELECT * FROM range(50000)", "max_rows": 100}).json()
    assert many["n_rows"] == 100 and many["truncated"]
    wide = client.post("/api/v1/sql", json={"sql": "SELECT repeat('x', 1000000) AS s FROM range(10)",
                                            "max_rows": 10})
    assert wide.status_code == 400 and "MB" in wide.json()["error"]
    started = time.perf_counter()  # gigabytes of lists built in one step: the worker's cap stops it
    huge = client.post("/api/v1/sql", json={"sql": "SELECT range(1000000) AS r FROM range(1000)"})
    assert huge.status_code == 400 and time.perf_counter() - started < 10
    assert any(w in huge.json()["error"] for w in ("memory", "time limit", "MB")), huge.json()
    started = time.perf_counter()
    slow = client.post("/api/v1/sql", json={"sql": "SELECT sum(a.range * b.range) FROM range(200000) a, "
                                                   "range(200000) b"})
    assert slow.status_code == 400 and "time limit" in slow.json()["error"]
    assert time.perf_counter() - started < 5  # stopped at the 1 s limit, not run to the end
    big = client.post("/api/v1/sql", content=b'{"sql": "' + b"x" * MAX_BODY_BYTES + b'"}',
                      headers={"content-type": "application/json"})
    assert big.status_code == 413
    long_sql = client.post("/api/v1/sql", json={"sql": "SELECT 1 -- " + "x" * readonly_sql.MAX_SQL_CHARS})
    assert long_sql.status_code == 422


def test_a_dataset_landed_again_is_served_fresh(served, make_dataset):
    client, expected, tmp_path = served
    name = expected["name"]
    assert client.get(f"/api/v1/datasets/{name}").json()["n_episodes"] == expected["n"]
    root = make_dataset(n_episodes=4, seed=9, name="another")
    with calibra.open(root, workspace=tmp_path / "ws"):
        pass
    assert len(client.get("/api/v1/datasets").json()) == 2


def test_concurrent_requests_all_answer(served):
    # Threads at once on one dataset: each request gets its own cursor, no shared DuckDB connection.
    from concurrent.futures import ThreadPoolExecutor

    client, expected, _ = served
    name = expected["name"]
    paths = [f"/api/v1/datasets/{name}/{p}" for p in ("score", "certify", "flags", "metrics", "distribution")] * 6
    with ThreadPoolExecutor(8) as pool:
        codes = list(pool.map(lambda p: client.get(p).status_code, paths))
    assert codes == [200] * len(paths)


def test_the_command_binds_localhost_and_warns_for_another_host(tmp_path, monkeypatch):
    import uvicorn
    from typer.testing import CliRunner

    from calibra.cli.main import app

    bound = []
    monkeypatch.setattr(uvicorn, "run", lambda application, host, port, **_: bound.append((host, port)))
    result = CliRunner().invoke(app, ["serve", "--workspace", str(tmp_path / "ws")])
    assert result.exit_code == 0 and bound[-1] == ("127.0.0.1", 7842)
    assert "warning" not in result.output
    result = CliRunner().invoke(app, ["serve", "--host", "0.0.0.0", "--port", "9000", "--workspace",
                                      str(tmp_path / "ws")])
    assert result.exit_code == 0 and bound[-1] == ("0.0.0.0", 9000)
    assert "warning: binding 0.0.0.0" in result.output and "no authentication" in result.output


def test_without_the_extra_serve_says_so_in_one_line(tmp_path, monkeypatch):
    from typer.testing import CliRunner

    from calibra.cli.main import app

    monkeypatch.setitem(sys.modules, "uvicorn", None)
    result = CliRunner().invoke(app, ["serve", "--workspace", str(tmp_path / "ws")])
    assert result.exit_code == 3 and "pip install 'calibra-robotics[serve]'" in result.output
    assert len(result.output.strip().splitlines()) == 1


def test_history_of_scheduled_audits_is_served(make_dataset, tmp_path):
    from typer.testing import CliRunner

    from calibra.cli.main import app

    root = make_dataset(n_episodes=5, seed=8)
    project = tmp_path / "lab"
    project.mkdir()
    assert CliRunner().invoke(app, ["init", str(project), "--dataset", f"arm={root}"]).exit_code == 0
    for _ in range(2):
        assert CliRunner().invoke(app, ["run", str(project)]).exit_code in (0, 1)
    with TestClient(create_app(project / ".calibra")) as client:
        name = client.get("/api/v1/datasets").json()[0]["name"]
        rows = client.get(f"/api/v1/datasets/{name}/history").json()
    assert len({r["run_id"] for r in rows}) == 2
    assert {"started_at", "score", "verdict", "metric", "mean"} <= set(rows[0])
    assert any(r["metric"] == "jerk_spike_rate" for r in rows)


def test_a_local_server_answers_only_requests_that_name_this_machine(make_dataset, tmp_path):
    home = tmp_path / "ws"
    with calibra.open(make_dataset(n_episodes=3, seed=12), workspace=home):
        pass
    app = create_app(home, allowed_hosts=["127.0.0.1", "localhost"])
    with TestClient(app, base_url="http://127.0.0.1:7842") as client:
        assert client.get("/api/v1/datasets").status_code == 200
        rebound = client.get("/api/v1/datasets", headers={"host": "evil.example"})  # DNS rebinding
        assert rebound.status_code == 400
