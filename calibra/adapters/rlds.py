"""RLDS / TFDS datasets: a folder with features.json, dataset_info.json and TFRecord shards.

Each record is one episode, a ``tf.train.Example`` whose per-step features are flattened as
``steps/<key>``. The feature spec comes from features.json through tensorflow-datasets (no
TensorFlow needed); records are parsed one at a time with TFDS's Example proto. Only numeric step
features become columns: image and video features are never decoded, and text only gives the task.
"""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import NamedTuple

from calibra.adapters import canonical, sharded, tfrecord
from calibra.adapters.base import CRITICAL, INFO, WARNING, Feature, Finding, file_key
from calibra.errors import BadInput, CalibraError
from calibra.lazy import np

NAME = "rlds"
OPTIONS = ("fps",)
FEATURES_JSON = "features.json"
DATASET_INFO_JSON = "dataset_info.json"
STATE_KEYS = ("observation/state", "observation/proprio", "observation/joint_pos", "observation/joint_positions",
              "observation/robot_state", "observation/qpos")
TIMESTAMP_KEYS = ("timestamp", "observation/timestamp")
TASK_KEYS = ("language_instruction", "observation/natural_language_instruction")
SHARD = re.compile(r"-(?P<split>[A-Za-z0-9_]+)\.tfrecord(-(?P<shard>\d+)-of-\d+)?$")
SEARCH_DEPTH = 3


def _tfds():
    try:
        import tensorflow_datasets as tfds
        from tensorflow_datasets.proto import tf_example_pb2
    except ImportError:
        raise CalibraError("reading RLDS needs tensorflow-datasets: pip install 'calibra-robotics[rlds]'") from None
    return tfds, tf_example_pb2


def _dataset_dirs(path: Path) -> list[Path]:
    """Folders at most three levels below ``path`` with features.json and TFRecord shards."""
    found = []
    for depth in range(SEARCH_DEPTH + 1):
        for spec in sorted(path.glob("/".join(["*"] * depth + [FEATURES_JSON]))):
            if any(spec.parent.glob("*.tfrecord*")):
                found.append(spec.parent)
    return found


def detect(path: Path) -> bool:
    return path.is_dir() and bool(_dataset_dirs(path))


def _dataset_dir(path: Path) -> Path:
    dirs = _dataset_dirs(path)
    if not dirs:
        raise BadInput(path, f"holds no {FEATURES_JSON} beside TFRecord shards")
    if len(dirs) > 1:
        shown = ", ".join(str(d.relative_to(path)) for d in dirs[:4])
        raise BadInput(path, f"holds {len(dirs)} TFDS datasets ({shown}): name one folder")
    return dirs[0]


def _shards(folder: Path) -> list[Path]:
    return sorted(p for p in folder.glob("*.tfrecord*") if p.is_file())


def fingerprint(path: Path) -> str:
    folder = _dataset_dir(path)
    files = [folder / FEATURES_JSON, *_shards(folder)]
    return ":".join(file_key(p) for p in files if p.exists())


def _leaves(tfds, feature, prefix: str = ""):
    """(key, connector) for every leaf of a FeaturesDict, keys joined with '/' as in the Example."""
    for key, sub in feature.items():
        name = f"{prefix}{key}"
        if isinstance(sub, tfds.features.FeaturesDict):
            yield from _leaves(tfds, sub, name + "/")
        else:
            yield name, sub


def _kind(tfds, connector) -> str:
    if isinstance(connector, tfds.features.Image | tfds.features.Video):
        return "image"
    if isinstance(connector, tfds.features.Text):
        return "text"
    if isinstance(connector, tfds.features.Tensor) and np.dtype(connector.np_dtype).kind in "fiub":
        return "numeric"
    return "other"


def _split_order(folder: Path) -> list[str]:
    try:
        info = json.loads((folder / DATASET_INFO_JSON).read_text())
        return [s["name"] for s in info.get("splits", [])]
    except (OSError, json.JSONDecodeError, KeyError, TypeError):
        return []


def _ordered_shards(folder: Path) -> list[tuple[str, Path]]:
    order = _split_order(folder)
    out = []
    for p in _shards(folder):
        m = SHARD.search(p.name)
        out.append((m.group("split") if m else "", p))
    rank = {name: i for i, name in enumerate(order)}
    return sorted(out, key=lambda sp: (rank.get(sp[0], len(rank)), sp[1].name))


def _values(feature, spec) -> np.ndarray:
    """The flat values of one Example feature, decoded as the spec's dtype."""
    kind = feature.WhichOneof("kind")
    dtype = np.dtype(spec.np_dtype)
    if kind == "float_list":
        return np.asarray(feature.float_list.value, dtype=np.float32)
    if kind == "int64_list":
        return np.asarray(feature.int64_list.value, dtype=np.int64).astype(dtype)
    if kind == "bytes_list":  # tensors TFDS stored as raw bytes
        return np.frombuffer(b"".join(feature.bytes_list.value), dtype=dtype)
    return np.zeros(0, dtype=dtype)


def _steps(example, specs: dict, n_steps: int) -> dict[str, np.ndarray]:
    out = {}
    for key, spec in specs.items():
        feature = example.features.feature.get(f"steps/{key}")
        if feature is None:
            continue
        values = _values(feature, spec)
        width = int(np.prod(spec.shape)) if spec.shape else 1
        if width and values.size == n_steps * width:
            out[key] = values.reshape((n_steps, *spec.shape)) if spec.shape else values
    return out


def _n_steps(example, specs: dict) -> int:
    for key in ("is_first", "is_last", "action"):
        feature = example.features.feature.get(f"steps/{key}")
        if feature is not None and key in specs:
            width = int(np.prod(specs[key].shape)) if specs[key].shape else 1
            return len(_values(feature, specs[key])) // max(width, 1)
    return 0


def _resolve_key(requested: str | None, candidates, numeric: dict, role: str, where: Path) -> list[str]:
    """The step keys that make ``role``: one key, or every leaf under a dict-valued key, in order."""
    if requested:
        for key in (requested, f"observation/{requested}"):
            if key in numeric:
                return [key]
            under = [k for k in numeric if k.startswith(key + "/")]
            if under:
                return under
        raise BadInput(where, f"has no numeric step feature '{requested}' for --{role}-key "
                              f"(step features: {', '.join(sorted(numeric))})")
    for key in candidates:
        if key in numeric:
            return [key]
        under = [k for k in numeric if k.startswith(key + "/")]
        if under:
            return under
    return []


def land(root: Path, source: str, steps_dir: Path, action_key: str | None = None, state_key: str | None = None,
         fps: float | None = None, on_step=None, mapper=None):
    """Stream a TFDS dataset folder's episodes into ``steps_dir``; raise BadInput when it cannot be used.
    A ``mapper`` (the Ray engine's) reads shards of TFRecord files as tasks; the episodes are written
    here, in order, so the numbering and the files are the same as without it."""
    tfds, tf_example_pb2 = _tfds()
    folder = _dataset_dir(Path(root))
    spec_path = folder / FEATURES_JSON
    try:
        features = tfds.features.FeatureConnector.from_config(str(folder))
    except Exception as exc:  # tfds raises several kinds for a malformed spec
        raise BadInput(spec_path, f"is not a TFDS feature spec ({type(exc).__name__}: {exc})") from None
    if "steps" not in features.keys() or not hasattr(features["steps"], "feature"):
        raise BadInput(spec_path, "has no 'steps' feature: not an RLDS dataset")
    leaves = dict(_leaves(tfds, features["steps"].feature))
    kinds = {k: _kind(tfds, c) for k, c in leaves.items()}
    # Numeric step features of a fixed shape (a dimension of None varies per step: not a column).
    numeric = {k: c for k, c in leaves.items() if kinds[k] == "numeric" and None not in tuple(c.shape or ())}
    action_keys = _resolve_key(action_key, ("action",), numeric, "action", spec_path)
    if not action_keys:
        raise BadInput(spec_path, f"has no steps/action feature; name one with --action-key "
                                  f"(step features: {', '.join(sorted(numeric))})")
    state_keys = _resolve_key(state_key, STATE_KEYS, numeric, "state", spec_path)
    timestamp_key = next((k for k in TIMESTAMP_KEYS if k in numeric and not numeric[k].shape), None)
    task_key = next((k for k in TASK_KEYS if kinds.get(k) == "text"), None)
    findings: list[Finding] = []
    if fps:
        rate = float(fps)
    else:
        rate = canonical.ASSUMED_FPS
        findings.append(Finding("fps_unknown", WARNING,
                                f"TFDS stores no control frequency; assumed {rate:g} Hz and timestamps = frame / fps: "
                                "pass --fps to set it"))
    specs = {k: Spec(str(np.dtype(c.np_dtype)), tuple(c.shape or ())) for k, c in numeric.items()}
    jobs = [(str(shard), str(shard.relative_to(folder)), split, specs, action_keys, state_keys, timestamp_key,
             task_key) for split, shard in _ordered_shards(folder)]
    writer = canonical.StepsWriter(steps_dir, rate)
    index = 0
    unended = truncated_inside = misplaced_first = 0
    for job, items in sharded.outcomes(jobs, read_shards, mapper, on_step, lambda job: Path(job[0]).name):
        rel = job[1]
        for item in items:
            if item[0] == "not_example":
                findings.append(Finding("unreadable_episode", CRITICAL,
                                        f"{rel} record {item[1]} is not a tf.train.Example ({item[2]})",
                                        scope="file", file=rel))
            elif item[0] == "damaged":
                findings.append(Finding("unreadable_file", CRITICAL,
                                        f"{rel}: {item[1]}; the records after it are missing", scope="file", file=rel))
            elif item[0] == "no_action":
                findings.append(Finding("unreadable_episode", CRITICAL,
                                        f"{rel} record {item[1]} has no {'/'.join(action_keys)} steps",
                                        scope="episode", episode_index=index, file=rel))
                index += 1
            else:
                _, record, first_misplaced, not_ended, cut = item
                misplaced_first += first_misplaced
                unended += not_ended
                truncated_inside += cut
                record.episode_index = index
                writer.add(record)
                index += 1
    if on_step:
        on_step("landing", done=len(jobs), total=len(jobs))
    if unended:
        findings.append(Finding("episode_end", WARNING,
                                f"{unended} of {index} episodes do not end on an is_last step (truncated episodes?)"))
    if truncated_inside:
        findings.append(Finding("episode_end", WARNING,
                                f"{truncated_inside} episodes hold steps after is_last; those steps were dropped"))
    if misplaced_first:
        findings.append(Finding("episode_start", WARNING,
                                f"{misplaced_first} episodes do not start with exactly one is_first step at step 0"))
    declared = _declared(folder)
    if declared.get("total_episodes") not in (None, index):
        findings.append(Finding("metadata", WARNING, f"{DATASET_INFO_JSON} declares {declared['total_episodes']} "
                                                     f"episodes; the shards hold {index}"))
    images = sorted(k for k, kind in kinds.items() if kind == "image")
    if images:
        findings.append(Finding("images", INFO, f"{len(images)} image feature(s) present, never decoded: "
                                                f"{', '.join(images)}"))
    feature_list = [Feature(f"steps/{k}", str(np.dtype(c.np_dtype)), list(c.shape),
                            "action" if k in action_keys else "state" if k in state_keys else "numeric")
                    for k, c in numeric.items()]
    feature_list += [Feature(f"steps/{k}", "uint8", list(getattr(leaves[k], "shape", []) or []), "image")
                     for k in images]
    notes = [] if action_keys == ["action"] else [f"action: {' + '.join(action_keys)}"]
    if not state_keys:
        notes.append("state: none found; state metrics will be empty (name one with --state-key)")
    elif not state_key:
        notes.append(f"state: using '{' + '.join(state_keys)}'")
    try:
        return canonical.build_landing(
            writer, source=source, root=Path(root), format=NAME, format_version=_version(folder), robot=None,
            features=feature_list, action_key="+".join(action_keys), state_key="+".join(state_keys) or None,
            key_notes=notes, image_columns=images, findings=findings,
            declared=declared,
        )
    except ValueError:
        raise BadInput(folder, "holds no episode with steps") from None



class Spec(NamedTuple):
    """A numeric step feature's dtype and shape: what decoding needs of a TFDS Tensor, picklable."""

    np_dtype: str
    shape: tuple


def read_shards(jobs: list[tuple]) -> list[list[tuple]]:
    """A map step (the engine may run it on shards of files): each TFRecord file's records in order,
    as ("ok", record, is_first misplaced, no is_last, steps after is_last), ("no_action", position),
    ("not_example", position, why), and a last ("damaged", why) where the file breaks off."""
    _, tf_example_pb2 = _tfds()
    out = []
    for path, rel, split, specs, action_keys, state_keys, timestamp_key, task_key in jobs:
        items = []
        try:
            for position, data in enumerate(tfrecord.read_records(Path(path))):
                try:
                    example = tf_example_pb2.Example.FromString(data)
                except Exception as exc:  # protobuf's DecodeError
                    items.append(("not_example", position, str(exc)))
                    continue
                n = _n_steps(example, specs)
                steps = _steps(example, specs, n)
                if not all(k in steps for k in action_keys):
                    items.append(("no_action", position))
                    continue
                first = steps.get("is_first")
                misplaced = bool(first is not None and n and (not first[0] or first[1:].any()))
                n, cut = _episode_end(steps, n)
                unended = bool(n and not cut and "is_last" in steps and not steps["is_last"][n - 1])
                record = _record(steps, n, -1, action_keys, state_keys, timestamp_key, _task(example, task_key),
                                 f"{rel}#{position}", split)
                items.append(("ok", record, misplaced, unended, cut))
        except tfrecord.DamagedRecord as exc:
            items.append(("damaged", str(exc)))
        out.append(items)
    return out


def _episode_end(steps: dict, n: int) -> tuple[int, bool]:
    """Frames up to and including the first is_last step; whether steps followed it."""
    is_last = steps.get("is_last")
    if is_last is None or n == 0:
        return n, False
    ends = np.flatnonzero(is_last[:n])
    if len(ends) and ends[0] < n - 1:
        return int(ends[0]) + 1, True
    return n, False


def _record(steps: dict, n: int, index: int, action_keys, state_keys, timestamp_key, task, source_file, split):
    def joined(keys):
        return np.concatenate([steps[k][:n].reshape(n, -1) for k in keys], axis=1)

    used = set(action_keys) | set(state_keys)
    timestamp = None
    if timestamp_key and timestamp_key in steps:
        t = np.asarray(steps[timestamp_key][:n], dtype=np.float64)
        timestamp = t - t[0]
    return canonical.EpisodeRecord(
        episode_index=index, action=joined(action_keys),
        state=joined(state_keys) if state_keys and all(k in steps for k in state_keys) else None,
        timestamp=timestamp,
        extras={k.replace("/", "."): v[:n] for k, v in steps.items() if k not in used},
        task=task, source_file=source_file, split=split or None,
    )


def _task(example, key: str | None) -> str | None:
    feature = example.features.feature.get(f"steps/{key}") if key else None
    if feature is None or not feature.bytes_list.value:
        return None
    return feature.bytes_list.value[0].decode("utf-8", "replace") or None


def _version(folder: Path) -> str:
    try:
        return str(json.loads((folder / DATASET_INFO_JSON).read_text()).get("version") or folder.name)
    except (OSError, json.JSONDecodeError):
        return folder.name


def _declared(folder: Path) -> dict:
    try:
        info = json.loads((folder / DATASET_INFO_JSON).read_text())
        lengths = [int(n) for s in info.get("splits", []) for n in s.get("shardLengths", [])]
    except (OSError, json.JSONDecodeError, TypeError, ValueError):
        return {}
    return {"total_episodes": sum(lengths)} if lengths else {}
