"""calibra watch while episodes are being recorded into a folder (LeRobot v2.1, LeRobot v3.0,
HDF5): every episode gets exactly one verdict, the planted bad ones FAIL with the right check, a
half-written file is never read as finished, and the CLI prints the lines, the remedies and the
log. The recorder runs on a thread beside the session."""

import io
import json
import shutil
import threading
import time

import numpy as np
import pyarrow.parquet as pq
import pytest
from typer.testing import CliRunner

import calibra
from calibra.cli.main import app
from calibra.synth import simulate_dataset
from calibra.synth.hdf5_writer import write_aloha
from calibra.synth.lerobot_writer import LeRobotV21Writer
from calibra.watch.session import Session, WatchOptions

pytestmark = pytest.mark.integration
FPS = 30.0
N = 8
# Episode 2 drops frames, 5 holds a NaN; tolerance 10 ms so the simulator's sub-ms clock jitter
# (which LeRobot's 0.1 ms default would flag on every episode) leaves the clean ones PASS.
DROPPED, NAN = 2, 5
TOLERANCE_S = 0.01


def _episodes():
    eps = simulate_dataset(N, 150, 6, FPS, seed=21, defects={})
    clean = simulate_dataset(N, 150, 6, FPS, seed=21, defects={"dropped_frames": 1.0})
    eps[DROPPED] = clean[DROPPED]
    eps[DROPPED].index = DROPPED
    eps[NAN].action[40, 1] = np.nan
    return eps


def _watch(root, workspace, record, expected: int, **options) -> list[tuple[str, dict]]:
    events: list[tuple[str, dict]] = []
    opts = WatchOptions(workspace=str(workspace), tolerance_s=TOLERANCE_S, settle_s=0.2, poll_s=0.05,
                        stale_after_s=None, from_start=True, **options)
    session = Session(root, opts, lambda kind, data: events.append((kind, data)))
    failure = []

    def recorder():
        try:
            record()
        except Exception as exc:  # surfaced by the test, not lost on the thread
            failure.append(exc)

    thread = threading.Thread(target=recorder)
    thread.start()
    session.run(stop_after=expected, timeout_s=120)
    thread.join()
    assert not failure, failure
    return events


def _judged_once(events, n=N) -> dict:
    """The verdicts by episode, after checking that each of the n episodes got exactly one and that
    no landing failed."""
    verdicts = [d for kind, d in events if kind == "verdict"]
    assert sorted(v["episode_index"] for v in verdicts) == list(range(n))  # each exactly once
    assert not [d for kind, d in events if kind == "error"]
    return {v["episode_index"]: v for v in verdicts}


def _check_verdicts(events, n=N):
    by = _judged_once(events, n)
    assert by[DROPPED]["verdict"] == "FAIL" and by[DROPPED]["headline"]["check"] == "dropped_frames"
    assert by[NAN]["verdict"] == "FAIL" and by[NAN]["headline"]["check"] == "nan_values"
    assert all(by[e]["verdict"] == "PASS" for e in range(n) if e not in (DROPPED, NAN)), \
        {e: by[e]["checks"] for e in by if by[e]["verdict"] != "PASS"}
    return by


def test_lerobot_v21_recording_with_a_half_written_file(tmp_path):
    root, eps = tmp_path / "rec", _episodes()
    half_written = 3
    waited = threading.Event()

    def record():
        writer = LeRobotV21Writer(root, FPS, 6)
        for ep in eps:
            if ep.index == half_written:  # the frames' file lands in two writes, 3 s apart
                buf = io.BytesIO()
                pq.write_table(writer.table(ep), buf)
                data, path = buf.getvalue(), writer.path(ep)
                path.write_bytes(data[: len(data) // 2])
                time.sleep(3.0)
                waited.set()
                with open(path, "ab") as fh:
                    fh.write(data[len(data) // 2:])
                writer.record(ep)
            else:
                writer.add(ep)
            time.sleep(0.3)
        writer.close()

    events = _watch(root, tmp_path / "ws", record, N)
    _check_verdicts(events)
    assert waited.is_set()
    waits = [d for kind, d in events if kind == "waiting"]
    assert any("episode_000003.parquet" in d["file"] and "footer" in d["why"] for d in waits), waits


def _v30_copy(source_ws, eps_done: int, src_root, out, tmp_path):
    """The first ``eps_done`` episodes as a v3.0 dataset, copied into ``out`` a file at a time
    under temporary names and renamed, meta/info.json last (as a recorder finishing an episode)."""
    stage = tmp_path / f"stage{eps_done}"
    with calibra.open(src_root, workspace=source_ws) as ds:
        ds.export(list(range(eps_done)), stage, version="v3.0")
    files = sorted(p for p in stage.rglob("*") if p.is_file() and p.name != "info.json")
    for p in [*files, stage / "meta" / "info.json"]:
        target = out / p.relative_to(stage)
        target.parent.mkdir(parents=True, exist_ok=True)
        tmp = target.with_name(f".{target.name}.tmp")
        shutil.copyfile(p, tmp)
        tmp.replace(target)
    shutil.rmtree(stage)


def test_lerobot_v30_recording(tmp_path):
    eps = _episodes()
    source = tmp_path / "source_v21"
    writer = LeRobotV21Writer(source, FPS, 6)
    for ep in eps:
        writer.add(ep)
    writer.close()
    root = tmp_path / "rec30"

    def record():
        for k in range(1, N + 1):
            _v30_copy(tmp_path / "source_ws", k, source, root, tmp_path)
            time.sleep(0.3)

    events = _watch(root, tmp_path / "ws", record, N)
    _check_verdicts(events)
    assert json.loads((root / "meta" / "info.json").read_text())["codebase_version"] == "v3.0"


def test_hdf5_recording_one_file_per_episode_held_open_while_written(tmp_path):
    import h5py

    root, eps = tmp_path / "aloha", _episodes()
    root.mkdir()

    def record():
        for ep in eps:
            if ep.index == 4:  # held open (and locked) for a second while written
                with h5py.File(root / "episode_4.hdf5", "w") as f:
                    f.create_dataset("action", data=ep.action)
                    time.sleep(1.0)
                    f.create_dataset("observations/qpos", data=ep.state)
            else:
                write_aloha([ep], root)
            time.sleep(0.3)

    events = _watch(root, tmp_path / "ws", record, N, source_options={"fps": FPS})
    by = _judged_once(events)
    assert by[NAN]["verdict"] == "FAIL" and by[NAN]["headline"]["check"] == "nan_values"
    # HDF5 stores no clock: frames are placed on the fps grid, so dropped frames cannot show here
    with calibra.open(root, workspace=tmp_path / "ws", source_options={"fps": FPS}) as ds:
        assert ds.sql("SELECT count(*) AS n FROM episodes")["n"][0] == N


def test_the_cli_prints_a_line_per_episode_with_remedies_and_a_log(tmp_path):
    root, eps = tmp_path / "rec", _episodes()
    writer = LeRobotV21Writer(root, FPS, 6)
    for ep in eps[:3]:
        writer.add(ep)

    def record():
        time.sleep(1.5)
        for ep in eps[3:]:
            writer.add(ep)
            time.sleep(0.2)

    thread = threading.Thread(target=record)
    thread.start()
    log = tmp_path / "session.jsonl"
    result = CliRunner().invoke(app, ["watch", str(root), "--workspace", str(tmp_path / "ws"), "--remediate",
                                      "--log-file", str(log), "--stop-after", str(N - 3), "--tolerance-s",
                                      str(TOLERANCE_S), "--timeout", "2m"])
    thread.join()
    assert result.exit_code == 2, result.output  # a FAIL among the verdicts
    assert "3 episodes already there" in result.output
    lines = [ln for ln in result.output.splitlines() if ln.startswith("[")]
    assert [ln.split("]")[0] for ln in lines] == [f"[{e}" for e in range(3, N)]
    assert f"[{NAN}] episode FAIL — nan_count = 1 (fails above 0)" in result.output
    assert f"--drop-episodes {NAN}" in result.output and "Repair or drop the episodes with NaN" in result.output
    assert "session: 5 episodes" in result.output
    logged = [json.loads(x) for x in log.read_text().splitlines()]
    assert [v["episode_index"] for v in logged] == list(range(3, N))


def test_stream_records_and_judges_episodes_from_json_lines(tmp_path):
    eps = _episodes()
    lines = []
    for ep in eps[:4]:
        for t, a, s in zip(ep.timestamp, ep.action, ep.state, strict=True):
            lines.append(json.dumps({"episode": ep.index, "t": float(t), "action": [None if np.isnan(x) else float(x)
                                                                                   for x in a],
                                     "state": s.tolist()}))
    lines.append(json.dumps({"episode": 4, "timestamps": eps[NAN].timestamp.tolist(),
                             "action": np.nan_to_num(eps[NAN].action, nan=1e30).tolist(),
                             "state": eps[NAN].state.tolist()}))
    out = tmp_path / "streamed"
    result = CliRunner().invoke(app, ["watch", str(out), "--stream", "--stream-fps", str(FPS), "--json",
                                      "--workspace", str(tmp_path / "ws"), "--tolerance-s", str(TOLERANCE_S),
                                      "--timeout", "2m"], input="\n".join(lines) + "\n")
    events = [json.loads(x) for x in result.output.splitlines()]
    verdicts = [e for e in events if e["event"] == "verdict"]
    assert [v["episode_index"] for v in verdicts] == [0, 1, 2, 3, 4], result.output
    assert verdicts[DROPPED]["verdict"] == "FAIL" and verdicts[DROPPED]["headline"]["check"] == "dropped_frames"
    assert events[-1]["event"] == "summary" and events[-1]["episodes"] == 5
    assert (out / "meta" / "info.json").is_file()
    bad = CliRunner().invoke(app, ["watch", str(tmp_path / "other"), "--stream", "--workspace",
                                   str(tmp_path / "ws")], input='{"episode": "x"}\n')
    assert bad.exit_code == 3 and "stdin line 1" in bad.output and "Traceback" not in bad.output


def test_mcap_bags_one_per_episode(tmp_path):
    from calibra.synth import mcap_writer

    root, eps = tmp_path / "bags", _episodes()
    root.mkdir()

    def record():
        for ep in eps:
            mcap_writer.write_bag([ep], root / f"episode_{ep.index:03d}.mcap")
            time.sleep(0.3)

    events = _watch(root, tmp_path / "ws", record, N, source_options={"fps": FPS})
    by = _judged_once(events)
    assert by[DROPPED]["verdict"] == "FAIL" and by[DROPPED]["headline"]["check"] == "dropped_frames"


def test_robomimic_demos_appended_to_one_file(tmp_path):
    import h5py

    path, eps = tmp_path / "demos.hdf5", _episodes()

    def opened():
        # The watcher reads the file between demos and HDF5 locks it while it does: a recorder
        # that reopens the file per demo waits for it (Isaac Lab's keeps it open throughout).
        for _ in range(200):
            try:
                return h5py.File(path, "a")
            except OSError:
                time.sleep(0.05)
        raise TimeoutError(path)

    def record():
        for ep in eps:
            with opened() as f:  # the file is locked while a demo is appended
                demo = f.require_group("data").create_group(f"demo_{ep.index}")
                demo.attrs["num_samples"] = len(ep.action)
                demo.create_dataset("actions", data=ep.action)
                time.sleep(0.2)
                demo.create_dataset("obs/joint_pos", data=ep.state)
            time.sleep(0.3)

    events = _watch(path, tmp_path / "ws", record, N, source_options={"fps": FPS})
    by = _judged_once(events)
    assert by[NAN]["verdict"] == "FAIL" and by[NAN]["headline"]["check"] == "nan_values"


def test_staleness_warns_once_and_ctrl_c_ends_with_a_summary(tmp_path):
    import signal
    import subprocess
    import sys

    root, eps = tmp_path / "rec", _episodes()
    writer = LeRobotV21Writer(root, FPS, 6)
    for ep in eps[:2]:
        writer.add(ep)
    watch = subprocess.Popen([sys.executable, "-m", "calibra", "watch", str(root), "--workspace", str(tmp_path / "ws"),
                              "--stale-after", "1s", "--json"], stdout=subprocess.PIPE, text=True)
    events = []
    try:
        for text in watch.stdout:
            events.append(json.loads(text))
            if events[-1]["event"] == "started":
                writer.add(eps[2])
            if events[-1]["event"] == "verdict":
                time.sleep(3)  # no new episode for three times --stale-after
                watch.send_signal(signal.SIGINT)
    finally:
        watch.wait(30)
    kinds = [e["event"] for e in events]
    assert kinds.count("verdict") == 1 and kinds.count("stale") == 1, kinds
    assert kinds[-1] == "summary" and events[-1]["interrupted"] and events[-1]["episodes"] == 1
    assert watch.returncode == 2  # episode 2, the one it judged, drops frames: FAIL


def test_the_example_recorder_integration_streams_a_real_dataset(tmp_path):
    import subprocess
    import sys
    from pathlib import Path

    from tests.conftest import NO_SHARED_DATA, SHARED_DATA

    if not SHARED_DATA.is_dir():
        pytest.skip(NO_SHARED_DATA)
    script = Path(__file__).resolve().parents[2] / "docs" / "examples" / "stream_from_recorder.py"
    env = {**__import__("os").environ, "CALIBRA_HOME": str(tmp_path / "ws")}
    done = subprocess.run([sys.executable, str(script), str(SHARED_DATA / "lerobot_v30_so101_record_test"),
                           str(tmp_path / "streamed")], capture_output=True, text=True, env=env, timeout=300)
    assert done.returncode in (0, 1, 2), done.stderr[-2000:]
    assert [ln.split("]")[0] for ln in done.stdout.splitlines() if ln.startswith("[")] == ["[0", "[1", "[2", "[3"]
    assert "session: 4 episodes" in done.stdout


def test_a_new_bag_that_sorts_before_older_ones_gets_its_own_verdict(tmp_path):
    # episode_10.mcap sorts before episode_8.mcap: the episodes are renumbered, and watch must
    # judge the new bag, not an old one again.
    from calibra.synth import mcap_writer

    root, eps = tmp_path / "bags", _episodes()
    root.mkdir()
    for i, ep in zip((8, 9), eps[:2], strict=True):
        mcap_writer.write_bag([ep], root / f"episode_{i}.mcap")

    def record():
        time.sleep(1.0)
        mcap_writer.write_bag([eps[NAN]], root / "episode_10.mcap")

    events = _watch(root, tmp_path / "ws", record, 3, source_options={"fps": FPS})
    verdicts = [d for kind, d in events if kind == "verdict"]
    assert len(verdicts) == 3
    newest = verdicts[-1]
    assert newest["verdict"] == "FAIL" and newest["headline"]["check"] == "nan_values"
