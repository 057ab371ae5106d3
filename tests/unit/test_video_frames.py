"""Frames per camera against the episode's rows: counted from an MP4's sample table without
reading a frame (v2.1), or from meta/episodes' time range (v3.0); a short video is a finding that
certify and watch report."""

import json
import struct

import pyarrow as pa
import pyarrow.parquet as pq
import pytest

import calibra
from calibra.adapters.mp4_frames import video_frames
from tests.conftest import SHARED_DATA

KEY = "observation.images.front"


def _box(kind: bytes, payload: bytes) -> bytes:
    return struct.pack(">I4s", 8 + len(payload), kind) + payload


def mp4(frames: int, mdat_bytes: int = 4096, moov_first: bool = False) -> bytes:
    """An MP4 of one video track of ``frames`` samples: ftyp, mdat (filler) and moov."""
    hdlr = _box(b"hdlr", b"\0" * 8 + b"vide" + b"\0" * 12)
    stsz = _box(b"stsz", b"\0" * 4 + struct.pack(">II", 0, frames))
    trak = _box(b"trak", _box(b"mdia", hdlr + _box(b"minf", _box(b"stbl", stsz))))
    sound = _box(b"trak", _box(b"mdia", _box(b"hdlr", b"\0" * 8 + b"soun" + b"\0" * 12)))
    moov = _box(b"moov", sound + trak)
    mdat = _box(b"mdat", b"\xff" * mdat_bytes)
    ftyp = _box(b"ftyp", b"isom\0\0\0\0isom")
    return ftyp + (moov + mdat if moov_first else mdat + moov)


@pytest.mark.parametrize("moov_first", [False, True])
def test_the_sample_table_gives_the_frames(tmp_path, moov_first):
    path = tmp_path / "v.mp4"
    path.write_bytes(mp4(123, moov_first=moov_first))
    assert video_frames(path) == 123
    path.write_bytes(b"not an mp4 at all")
    assert video_frames(path) is None


@pytest.mark.skipif(not (SHARED_DATA / "lerobot_v21_so101_bimanual_cloth").is_dir(), reason="real data absent")
def test_a_real_lerobot_video():
    cam = SHARED_DATA / "lerobot_v21_so101_bimanual_cloth/videos/chunk-000/observation.images.cam0/episode_000000.mp4"
    rows = pq.read_metadata(SHARED_DATA / "lerobot_v21_so101_bimanual_cloth/data/chunk-000/episode_000000.parquet")
    assert video_frames(cam) == rows.num_rows == 348


def _rows(root, episode: int) -> int:
    return pq.read_metadata(root / f"data/chunk-000/episode_{episode:06d}.parquet").num_rows


def _with_videos(root, frames: dict[int, int]):
    info_path = root / "meta" / "info.json"
    info = json.loads(info_path.read_text())
    info["features"][KEY] = {"dtype": "video", "shape": [64, 64, 3], "names": ["height", "width", "channels"]}
    info["video_path"] = "videos/chunk-{episode_chunk:03d}/{video_key}/episode_{episode_index:06d}.mp4"
    info_path.write_text(json.dumps(info))
    for episode, n in frames.items():
        path = root / f"videos/chunk-000/{KEY}/episode_{episode:06d}.mp4"
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(mp4(n))


def test_a_short_video_is_a_finding_certify_and_watch_report(make_dataset, tmp_path):
    root = make_dataset(n_episodes=4, n_frames=120, seed=3, defects={})
    rows = _rows(root, 2)
    # 0: as many frames as rows; 1: one more (an encoder's rounding); 2: 30 frames short; 3: no file
    _with_videos(root, {0: _rows(root, 0), 1: _rows(root, 1) + 1, 2: rows - 30})
    with calibra.open(root, workspace=tmp_path / "ws") as ds:
        found = ds.sql("SELECT episode_index, message FROM findings WHERE \"check\" = 'video_frames'").to_dicts()
        assert [f["episode_index"] for f in found] == [2]
        assert f"holds {rows - 30} frames, the episode {rows} rows (-30)" in found[0]["message"]
        certificate = ds.certify()
        assert any(f"camera {KEY} holds {rows - 30} frames" in w["message"] for w in certificate["warnings"])
        verdicts = {v["episode_index"]: v for v in ds.episode_verdicts([0, 2], tolerance_s=0.01)}
    assert verdicts[2]["verdict"] == "WARN" and verdicts[2]["headline"]["check"] == "video_frames"
    assert "re-record the episode" in verdicts[2]["remediation"][0]
    assert verdicts[0]["verdict"] == "PASS"


def test_v30_frames_come_from_the_episodes_time_range(make_dataset, tmp_path):
    root = make_dataset(n_episodes=3, n_frames=100, seed=4, defects={})
    with calibra.open(root, workspace=tmp_path / "ws") as ds:
        ds.export([0, 1, 2], tmp_path / "v30", version="v3.0")
    v30 = tmp_path / "v30"
    info = json.loads((v30 / "meta" / "info.json").read_text())
    info["features"][KEY] = {"dtype": "video", "shape": [64, 64, 3], "names": None}
    (v30 / "meta" / "info.json").write_text(json.dumps(info))
    meta = next((v30 / "meta" / "episodes").rglob("*.parquet"))
    t = pq.read_table(meta)
    fps, lengths = info["fps"], t["length"].to_pylist()
    starts = [0.0, lengths[0] / fps, (lengths[0] + lengths[1]) / fps]
    # episodes 0 and 1: their rows' worth of video; episode 2: 20 frames short
    ends = [starts[0] + lengths[0] / fps, starts[1] + lengths[1] / fps, starts[2] + (lengths[2] - 20) / fps]
    t = t.append_column(f"videos/{KEY}/from_timestamp", pa.array(starts)).append_column(
        f"videos/{KEY}/to_timestamp", pa.array(ends))
    pq.write_table(t, meta)
    with calibra.open(v30, workspace=tmp_path / "ws") as ds:
        found = ds.sql("SELECT episode_index FROM findings WHERE \"check\" = 'video_frames'")["episode_index"]
    assert found.to_list() == [2]
