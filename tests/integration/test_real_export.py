"""Coresets of the real LeRobot datasets exported as LeRobot: the export lands back to exactly the
kept episodes, its meta/ agrees with its data, and lerobot-doctor finds nothing the source itself
does not already fail on (most sources here lack their videos)."""

import json
import os
import shutil
import subprocess

import pytest
from typer.testing import CliRunner

import calibra
from calibra.cli.main import app
from tests.conftest import NO_SHARED_DATA, SHARED_DATA

pytestmark = pytest.mark.integration
DOCTOR = os.environ.get("LEROBOT_DOCTOR") or shutil.which("lerobot-doctor")


def _fails(path) -> set[str]:
    report = json.loads(subprocess.run([DOCTOR, "check", str(path), "--json"], capture_output=True, text=True,
                                       timeout=600).stdout)
    return {c["name"] for c in report["checks"] for m in c["messages"] if m["severity"] == "FAIL"}


@pytest.mark.parametrize("name,version", [("lerobot_v21_unitree_g1_inspire", "v2.1"),
                                          ("lerobot_v21_unitree_g1_inspire", "v3.0"),
                                          ("lerobot_v30_piper_act_grape", "v3.0"),
                                          ("lerobot_v30_piper_act_grape", "v2.1"),
                                          ("lerobot_v21_so101_bimanual_cloth", "v2.1")])
def test_export_of_a_real_dataset(name, version, tmp_path):
    source = SHARED_DATA / name
    if not source.is_dir():
        pytest.skip(NO_SHARED_DATA)
    out = tmp_path / "export"
    result = CliRunner().invoke(app, ["prune", str(source), "--keep", "0.3", "--export", str(out),
                                      "--export-version", version, "--json"])
    assert result.exit_code == 0, result.output
    data = json.loads(result.stdout)
    kept = data["keep_episode_ids"]
    with calibra.open(out) as ds:
        assert (ds.info["n_episodes"], ds.info["format_version"]) == (len(kept), version)
        frames = ds.info["n_frames"]
        bad = ds.sql("""SELECT "check", message FROM findings
                         WHERE severity <> 'info' AND "check" IN ('metadata', 'episode_length', 'missing_episodes',
                                                                  'index_continuity')""")\
            .to_dicts()
    with calibra.open(source) as ds:
        expected = ds.sql("SELECT sum(n_frames) AS n FROM episodes WHERE episode_index IN (SELECT unnest($k))",
                          {"k": kept})["n"][0]
    assert frames == expected and bad == []
    if name == "lerobot_v21_so101_bimanual_cloth" and 0 in kept:  # the one episode whose videos are here
        assert data["export"]["videos_linked"] == 2
    if DOCTOR:
        assert _fails(out) <= _fails(source)
