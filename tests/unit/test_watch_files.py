"""What watch counts as a finished file, its durations, and a session without watchdog (polling)."""

import io
import sys
import threading
import time

import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from calibra.cli.watch import parse_duration
from calibra.errors import BadInput
from calibra.synth import simulate_dataset
from calibra.synth.lerobot_writer import LeRobotV21Writer
from calibra.watch import files
from calibra.watch.session import Session, WatchOptions


def test_unfinished_files_are_told_from_finished_ones(tmp_path):
    buf = io.BytesIO()
    pq.write_table(pa.table({"x": list(range(100))}), buf)
    whole, half = tmp_path / "a.parquet", tmp_path / "b.parquet"
    whole.write_bytes(buf.getvalue())
    half.write_bytes(buf.getvalue()[:300])
    assert files.unfinished(whole) is None and "footer" in files.unfinished(half)
    (tmp_path / "a.json").write_text('{"total_episodes": 3}')
    (tmp_path / "b.json").write_text('{"total_epis')
    assert files.unfinished(tmp_path / "a.json") is None and files.unfinished(tmp_path / "b.json")
    (tmp_path / "a.jsonl").write_text('{"a": 1}\n{"a": 2}\n')
    (tmp_path / "b.jsonl").write_text('{"a": 1}\n{"a": ')
    assert files.unfinished(tmp_path / "a.jsonl") is None and "inside a line" in files.unfinished(tmp_path / "b.jsonl")
    (tmp_path / "bag.mcap").write_bytes(b"\x89MCAP0\r\n" + b"\0" * 64)
    assert "footer" in files.unfinished(tmp_path / "bag.mcap")
    (tmp_path / "bag.mcap").write_bytes(b"\x89MCAP0\r\n" + b"\0" * 64 + b"\x89MCAP0\r\n")
    assert files.unfinished(tmp_path / "bag.mcap") is None


def test_lerobot_meta_must_agree_with_its_data(tmp_path):
    eps = simulate_dataset(3, 40, 4, 30.0, seed=1, defects={})
    writer = LeRobotV21Writer(tmp_path / "rec", 30.0, 4)
    writer.add(eps[0])
    assert files.lerobot_disagreement(tmp_path / "rec") is None
    table = writer.table(eps[1])
    path = writer.path(eps[1])
    pq.write_table(table, path)  # the frames are there, meta/ not yet
    assert "declares 1 episodes, data/ holds 2 files" in files.lerobot_disagreement(tmp_path / "rec")
    writer.record(eps[1])
    assert files.lerobot_disagreement(tmp_path / "rec") is None


@pytest.mark.parametrize(("text", "seconds"), [("30s", 30), ("10m", 600), ("1h", 3600), ("2.5", 2.5), ("off", None)])
def test_durations(text, seconds):
    assert parse_duration(text, "--stale-after") == seconds


def test_a_bad_duration_is_bad_input():
    with pytest.raises(BadInput, match="--timeout takes a duration"):
        parse_duration("ten minutes", "--timeout")


def test_without_watchdog_the_session_polls(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "watchdog", None)
    monkeypatch.setitem(sys.modules, "watchdog.observers", None)
    eps = simulate_dataset(3, 60, 4, 30.0, seed=2, defects={})
    root = tmp_path / "rec"
    writer = LeRobotV21Writer(root, 30.0, 4)
    writer.add(eps[0])
    events = []
    session = Session(root, WatchOptions(workspace=str(tmp_path / "ws"), settle_s=0.1, poll_s=0.05,
                                         stale_after_s=None), lambda kind, data: events.append((kind, data)))

    def record():
        time.sleep(1.0)
        for ep in eps[1:]:
            writer.add(ep)
            time.sleep(0.3)

    thread = threading.Thread(target=record)
    thread.start()
    session.run(stop_after=2, timeout_s=60)
    thread.join()
    assert [d["episode_index"] for kind, d in events if kind == "verdict"] == [1, 2]
    assert events[0] == ("started", {"path": str(root), "existing": 1,
                                     "existing_verdicts": events[0][1]["existing_verdicts"]})


def test_an_mp4_without_its_index_is_unfinished(tmp_path):
    from tests.unit.test_video_frames import mp4

    done, partial = tmp_path / "a.mp4", tmp_path / "b.mp4"
    done.write_bytes(mp4(30))
    partial.write_bytes(mp4(30)[:-20])
    assert files.unfinished(done) is None and "MP4 index" in files.unfinished(partial)


def test_a_stream_that_repeats_an_episode_number_is_bad_input(tmp_path):
    from calibra.watch.stream import StreamRecorder

    rec = StreamRecorder(tmp_path / "s", 30.0)
    for episode in (0, 1):
        for t in range(5):
            rec.feed(f'{{"episode": {episode}, "t": {t / 30}, "action": [0.1, 0.2], "state": [0.1, 0.2]}}')
    with pytest.raises(BadInput, match="episode 0 was recorded already"):
        rec.feed('{"episode": 0, "t": 0.0, "action": [0.1, 0.2], "state": [0.1, 0.2]}')


def _recorded_session(tmp_path, events, n_episodes=2, **options):
    """A recording of ``n_episodes`` already written, and a Session on it that judges them all
    (``options`` override the WatchOptions)."""
    eps = simulate_dataset(n_episodes, 60, 4, 30.0, seed=3, defects={})
    root = tmp_path / "rec"
    writer = LeRobotV21Writer(root, 30.0, 4)
    for ep in eps:
        writer.add(ep)
    options = WatchOptions(**{"workspace": str(tmp_path / "ws"), "settle_s": 0.0, "poll_s": 0.05,
                              "stale_after_s": None, "from_start": True, **options})
    return root, Session(root, options, lambda kind, data: events.append((kind, data)))


@pytest.mark.parametrize("failure", ["duckdb", "bad input"])
def test_a_file_replaced_while_it_is_read_is_judged_again(tmp_path, monkeypatch, failure):
    # A v3.0 recorder rewrites its data file each episode; one rewritten during the landing made
    # DuckDB fail on the half-old file (CI, twice: once raw, once as the LeRobot adapter's "data
    # files cannot be read together"). Watch must read again, not stop or report an error.
    import duckdb

    error = duckdb.Error("don't know what type: ") if failure == "duckdb" else \
        BadInput(tmp_path / "rec" / "data", "data files cannot be read together (invalid TType)")
    events, calls = [], []
    root, session = _recorded_session(tmp_path, events)
    judge = Session._verdicts

    def racing(self, fresh):
        calls.append(fresh)
        if len(calls) == 1:
            data = sorted((root / "data").rglob("*.parquet"))[0]
            time.sleep(0.01)
            data.write_bytes(data.read_bytes())  # the same bytes, a new modification time
            raise error
        return judge(self, fresh)

    monkeypatch.setattr(Session, "_verdicts", racing)
    session.run(stop_after=2, timeout_s=60)
    assert len(calls) == 2
    assert [d["episode_index"] for kind, d in events if kind == "verdict"] == [0, 1]
    assert not [d for kind, d in events if kind == "error"]


def test_a_read_error_with_nothing_changed_is_raised(tmp_path, monkeypatch):
    import duckdb

    root, session = _recorded_session(tmp_path, [])

    def broken(self, fresh):
        raise duckdb.Error("don't know what type: ")

    monkeypatch.setattr(Session, "_verdicts", broken)
    with pytest.raises(duckdb.Error):
        session.step()


def test_a_slow_first_look_is_not_the_recorder_falling_silent(tmp_path, monkeypatch):
    # The recorder's silence counts from the end of the first landing: one that took longer than
    # --stale-after (a busy CI machine) said "stale" right after "started".
    from calibra.watch import session as session_module

    events = []
    _, session = _recorded_session(tmp_path, events, n_episodes=1, stale_after_s=0.5, from_start=False)
    opened = session_module.open_dataset

    def slow(*args, **kwargs):
        time.sleep(0.8)
        return opened(*args, **kwargs)

    monkeypatch.setattr(session_module, "open_dataset", slow)
    session.step()
    session.step()
    assert [kind for kind, _ in events] == ["started"]
