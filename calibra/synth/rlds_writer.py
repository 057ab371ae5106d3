"""Simulated episodes written as an RLDS / TFDS dataset folder, with TFDS's own feature spec and
Example serializer (no TensorFlow needed) and Calibra's TFRecord framing."""

from __future__ import annotations

import io
import json
from pathlib import Path

from calibra.adapters.tfrecord import write_records
from calibra.lazy import np
from calibra.synth.arm import Episode


def _features(dim: int, image_shape):
    import tensorflow_datasets as tfds

    observation = {"state": tfds.features.Tensor(shape=(dim,), dtype=np.float32)}
    if image_shape:
        observation["image"] = tfds.features.Image(shape=image_shape, encoding_format="jpeg")
    return tfds.features.FeaturesDict({
        "steps": tfds.features.Dataset({
            "action": tfds.features.Tensor(shape=(dim,), dtype=np.float32),
            "observation": tfds.features.FeaturesDict(observation),
            "reward": tfds.features.Scalar(dtype=np.float32),
            "is_first": tfds.features.Scalar(dtype=np.bool_),
            "is_last": tfds.features.Scalar(dtype=np.bool_),
            "is_terminal": tfds.features.Scalar(dtype=np.bool_),
            "language_instruction": tfds.features.Text(),
        }),
        "episode_metadata": tfds.features.FeaturesDict({"episode_id": tfds.features.Scalar(dtype=np.int64)}),
    })


def write_tfds(episodes: list[Episode], folder: Path, name: str = "calibra_sim", split: str = "train",
               image_shape: tuple[int, ...] | None = None, seed: int = 0) -> Path:
    """``folder/{features.json, dataset_info.json, <name>-<split>.tfrecord-00000-of-00001}``.

    Images are random bytes behind a JPEG marker: never decodable, so a reader that decoded them
    would fail — which is what the tests want to know.
    """
    from tensorflow_datasets.core import example_serializer

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(seed)
    dim = episodes[0].action.shape[1]
    features = _features(dim, image_shape)
    serializer = example_serializer.ExampleSerializer(features.get_serialized_info())

    def records():
        for ep in episodes:
            n = len(ep.action)
            steps = []
            for t in range(n):
                observation = {"state": ep.state[t]}
                if image_shape:
                    observation["image"] = io.BytesIO(b"\xff\xd8" + rng.bytes(64))
                steps.append({"action": ep.action[t], "observation": observation, "reward": 0.0,
                              "is_first": t == 0, "is_last": t == n - 1, "is_terminal": t == n - 1,
                              "language_instruction": ep.task})
            example = {"steps": steps, "episode_metadata": {"episode_id": ep.index}}
            yield serializer.serialize_example(features.encode_example(example))

    write_records(folder / f"{name}-{split}.tfrecord-00000-of-00001", records())
    features.save_config(str(folder))
    info = {"name": name, "version": "1.0.0", "fileFormat": "tfrecord",
            "splits": [{"name": split, "shardLengths": [str(len(episodes))],
                        "filepathTemplate": "{DATASET}-{SPLIT}.{FILEFORMAT}-{SHARD_X_OF_Y}"}]}
    (folder / "dataset_info.json").write_text(json.dumps(info, indent=2))
    return folder
