"""Hub IDs: parsing, the Hugging Face cache under HF_HUB_OFFLINE, and a download from a fake Hub
served on localhost that must never be asked for videos/. No test touches the real Hub."""

import json
import os
import shutil

import pytest

import calibra
from calibra.adapters.hub import parse_hub_id

REVISION = "0123456789abcdef0123456789abcdef01234567"


@pytest.mark.parametrize("source, expected", [
    ("lerobot/pusht", ("lerobot/pusht", None)),
    ("hf://lerobot/pusht", ("lerobot/pusht", None)),
    ("hf://datasets/lerobot/pusht", ("lerobot/pusht", None)),
    ("lerobot/pusht@v2.1", ("lerobot/pusht", "v2.1")),
    ("just_a_name", None),
    ("/abs/path/to/data", None),
])
def test_parse_hub_id(source, expected):
    assert parse_hub_id(source) == expected


def _seed_cache(dataset_root, repo_id):
    cache = os.environ["HF_HUB_CACHE"]
    repo = os.path.join(cache, "datasets--" + repo_id.replace("/", "--"))
    shutil.copytree(dataset_root, os.path.join(repo, "snapshots", REVISION))
    os.makedirs(os.path.join(repo, "refs"))
    with open(os.path.join(repo, "refs", "main"), "w") as f:
        f.write(REVISION)


def test_cached_hub_dataset_lands_offline_under_every_spelling(make_dataset):
    _seed_cache(make_dataset(n_episodes=4), "lerobot/fake_pusht")
    folders = set()
    for source in ("lerobot/fake_pusht", "hf://lerobot/fake_pusht", "hf://datasets/lerobot/fake_pusht"):
        with calibra.open(source) as ds:
            assert ds.info["revision"] == REVISION
            assert ds.sql("SELECT count(*) AS n FROM episodes")["n"][0] == 4
            folders.add(ds.workspace)
    assert len(folders) == 1
    assert next(iter(folders)).name.startswith("lerobot__fake_pusht-")


def test_dataset_json_records_the_hub_identity(make_dataset):
    _seed_cache(make_dataset(n_episodes=2), "someone/tiny")
    with calibra.open("someone/tiny") as ds:
        info = json.loads((ds.workspace / "dataset.json").read_text())
    assert info["identity"] == "hub:someone/tiny" and info["source"] == "someone/tiny"


def test_download_from_a_fake_hub_fetches_meta_and_data_never_videos(make_dataset, monkeypatch):
    from tests.fake_hub import COMMIT, FakeHub

    root = make_dataset(n_episodes=3)
    video = root / "videos" / "chunk-000" / "observation.images.front" / "episode_000000.mp4"
    video.parent.mkdir(parents=True)
    video.write_bytes(b"\x00" * 1024)
    with FakeHub({"lab/fake": root}) as hub:
        monkeypatch.setenv("HF_HUB_OFFLINE", "0")
        monkeypatch.setenv("HF_ENDPOINT", hub.url)
        # huggingface-hub reads HF_HUB_OFFLINE once, at import: a process started online.
        import huggingface_hub.constants

        monkeypatch.setattr(huggingface_hub.constants, "HF_HUB_OFFLINE", False)
        with calibra.open("hf://datasets/lab/fake") as ds:
            assert ds.info["revision"] == COMMIT
            assert ds.sql("SELECT count(DISTINCT episode_index) AS n FROM steps")["n"][0] == 3
    fetched = [p for p in hub.requests if "/resolve/" in p]
    assert fetched and any("/data/" in p for p in fetched) and any("/meta/" in p for p in fetched)
    assert not any("videos" in p for p in fetched)
