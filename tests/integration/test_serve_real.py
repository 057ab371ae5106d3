"""calibra serve on real datasets: the API answers what the library reports (the CLI's --json),
and the dashboard, served by uvicorn on localhost, renders in headless Chromium."""

import json
import re
import socket
import threading
import time

import pytest

pytest.importorskip("fastapi", reason="the serve extra is not installed (pip install 'calibra-robotics[serve]')")
import uvicorn  # noqa: E402
from fastapi.testclient import TestClient  # noqa: E402

import calibra  # noqa: E402
from calibra.reports.jsonable import finite  # noqa: E402
from calibra.serve.app import create_app  # noqa: E402
from tests.browser import chromium, needs_chromium, png_size  # noqa: E402
from tests.conftest import NO_SHARED_DATA, SHARED_DATA, shared_path  # noqa: E402

pytestmark = [pytest.mark.integration, pytest.mark.skipif(not SHARED_DATA.is_dir(), reason=NO_SHARED_DATA)]
REAL = ["lerobot_v30_so101_record_test", "lerobot_v21_so101_bimanual_cloth",
        "isaaclab_hdf5_indy7_reach/datasets/dataset.hdf5"]


@pytest.fixture(scope="module")
def home(tmp_path_factory):
    home = tmp_path_factory.mktemp("serve") / "ws"
    for name in REAL:
        calibra.open(shared_path(name), workspace=home).close()
    return home


def _same(a, b) -> bool:
    return json.loads(json.dumps(finite(a), default=str)) == json.loads(json.dumps(finite(b), default=str))


def test_the_api_answers_what_the_library_reports(home):
    expected = {}
    for name in REAL:  # before the server opens the catalogs (it locks their configuration)
        with calibra.open(shared_path(name), workspace=home) as ds:
            expected[ds.workspace.name] = {"score": ds.score(), "certify": ds.certify(), "audit": ds.audit(),
                                           "distribution": ds.distribution(), "n": ds.info["n_episodes"],
                                           "flags": ds.sql("SELECT count(*) AS n FROM flags")["n"][0]}
    with TestClient(create_app(home)) as client:
        listing = client.get("/api/v1/datasets").json()
        assert sorted(row["name"] for row in listing) == sorted(expected)
        for row in listing:
            want = expected[row["name"]]
            assert row["n_episodes"] == want["n"] and row["verdict"] == want["certify"]["verdict"]
            for path in ("score", "certify", "audit", "distribution"):
                got = client.get(f"/api/v1/datasets/{row['name']}/{path}").json()
                if path == "audit":  # what the open computed or reused, not the dataset: the server opened nothing
                    got.pop("materialisation"), want[path].pop("materialisation")
                assert _same(got, want[path]), (row["name"], path)
            assert len(client.get(f"/api/v1/datasets/{row['name']}/flags").json()) == min(want["flags"], 1000)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def server(home):
    port = _free_port()
    srv = uvicorn.Server(uvicorn.Config(create_app(home), host="127.0.0.1", port=port, log_level="warning"))
    thread = threading.Thread(target=srv.run, daemon=True)
    thread.start()
    deadline = time.monotonic() + 30
    while not srv.started and time.monotonic() < deadline:
        time.sleep(0.05)
    assert srv.started
    yield f"http://127.0.0.1:{port}"
    srv.should_exit = True
    thread.join(10)


@needs_chromium
def test_the_dashboard_renders_in_chromium(server, home, tmp_path):
    with TestClient(create_app(home)) as client:
        listing = client.get("/api/v1/datasets").json()
    chosen = next(d for d in listing if d["name"].startswith("lerobot_v21_so101_bimanual_cloth"))
    url = f"{server}/#dataset={chosen['name']}&episode=3"
    dom = chromium("--virtual-time-budget=15000", "--dump-dom", url, tmp_path=tmp_path).stdout
    assert set(re.findall(r'<tr class="pick[^"]*" data-dataset="([^"]+)"', dom)) == {d["name"] for d in listing}
    assert re.search(r'id="verdict" class="[A-Z]+">' + re.escape(chosen["verdict"]), dom)
    assert len(re.findall(r'class="hist" data-metric="', dom)) >= 20  # one distribution per metric
    assert re.search(r'<svg[^>]*data-episode="3"', dom)
    action_dim = len(client_trace(home, chosen["name"])[0])
    assert dom.count("<polyline") == action_dim  # one line per action dimension of episode 3
    assert 'id="error" hidden' in dom  # no request failed
    assert "No recorded runs" in dom
    shot = tmp_path / "dashboard.png"
    chromium("--virtual-time-budget=15000", f"--screenshot={shot}", "--window-size=1280,1800", url,
             tmp_path=tmp_path)
    data = shot.read_bytes()
    assert png_size(data) == (1280, 1800) and len(data) > 50_000  # a page of plots, not a blank one


def client_trace(home, name):
    with TestClient(create_app(home)) as client:
        return client.get(f"/api/v1/datasets/{name}/episodes/3/trace").json()["action"]
