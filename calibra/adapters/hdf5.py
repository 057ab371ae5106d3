"""HDF5 demonstrations: robomimic / Isaac Lab / MimicGen files and ALOHA one-episode files.

robomimic layout: ``data/demo_N/{actions, obs/<key>, states, rewards, dones}`` with ``num_samples``
and ``success`` attributes per demo and ``env_args`` (JSON) on ``data``. ALOHA / ACT layout: one
episode per file, ``/action``, ``/observations/{qpos, qvel, images/<camera>}``. A source is one
file or a folder of them (searched recursively). Episodes are streamed one at a time into steps/;
only the datasets that become columns are read, never an image.
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass
from pathlib import Path

from calibra.adapters import canonical, sharded
from calibra.adapters.base import CRITICAL, INFO, WARNING, Feature, Finding, file_key
from calibra.errors import BadInput, CalibraError
from calibra.lazy import np

NAME = "hdf5"
SUFFIXES = (".hdf5", ".h5", ".he5")
OPTIONS = ("fps", "obs_key_pos", "obs_key_quat")
HDF5_SIGNATURE = b"\x89HDF\r\n\x1a\n"

ROBOMIMIC_STATE_KEYS = ("obs/joint_pos", "obs/robot0_joint_pos", "obs/qpos", "states")
ALOHA_STATE_KEYS = ("observations/qpos", "observations/joint_positions", "qpos")
ROBOMIMIC_FPS = 20.0  # robosuite's default control_freq
ALOHA_FPS = 50.0  # ACT / ALOHA record at 50 Hz
DEMO_KEY = re.compile(r"demo_(\d+)$")
EPISODE_FILE = re.compile(r"(\d+)$")
IMAGE_WORDS = ("image", "rgb", "depth", "camera", "cam_")


def _h5py():
    try:
        import h5py
    except ImportError:
        raise CalibraError("reading HDF5 needs h5py: pip install 'calibra-robotics[hdf5]'") from None
    return h5py


def _files(path: Path) -> list[Path]:
    if path.is_file():
        return [path]
    return sorted(p for p in path.rglob("*") if p.is_file() and p.suffix.lower() in SUFFIXES)


def _is_hdf5(path: Path) -> bool:
    if path.suffix.lower() in SUFFIXES:
        return True
    try:
        with open(path, "rb") as fh:
            return fh.read(8) == HDF5_SIGNATURE
    except OSError:
        return False


def detect(path: Path) -> bool:
    if path.is_file():
        return _is_hdf5(path)
    return path.is_dir() and any(True for _ in _files(path))


def fingerprint(path: Path) -> str:
    return ":".join(file_key(p) for p in _files(path))


@dataclass
class _Episode:
    file: Path
    group: str  # "/" for an ALOHA file, "data/demo_N" for robomimic
    number: int | None
    layout: str  # robomimic | aloha


def _is_image(name: str, dset) -> bool:
    lowered = name.lower()
    return dset.ndim >= 3 and (dset.dtype == np.uint8 or any(w in lowered for w in IMAGE_WORDS))


def _per_step_datasets(group, n: int, h5py) -> tuple[dict[str, object], list[str]]:
    """Numeric datasets under ``group`` with one row per frame, and the image datasets' names."""
    numeric, images = {}, []

    def visit(name, obj):
        if not isinstance(obj, h5py.Dataset) or name.startswith("initial_state"):
            return
        if _is_image(name, obj):
            images.append(name)
        elif obj.ndim >= 1 and obj.shape[0] == n and obj.dtype.kind in "fiub":
            numeric[name] = obj

    group.visititems(visit)
    return numeric, images


def _pick(requested: str | None, candidates, available: dict, role: str, where: str) -> str | None:
    if requested:
        for key in (requested, f"obs/{requested}", f"observations/{requested}"):
            if key in available:
                return key
        raise BadInput(where, f"has no dataset '{requested}' for --{role}-key "
                              f"(per-step datasets: {', '.join(sorted(available))})")
    return next((k for k in candidates if k in available), None)


def _episodes(files: list[Path], h5py, findings: list[Finding], root: Path) -> list[_Episode]:
    found: list[_Episode] = []
    for path in files:
        rel = str(path.relative_to(root)) if path != root else path.name
        try:
            with h5py.File(path, "r") as f:
                if isinstance(f.get("data"), h5py.Group):
                    demos = [(int(m.group(1)), k) for k in f["data"] if (m := DEMO_KEY.match(k))]
                    if not demos:
                        raise _NotDemos("its data/ group holds no demo_N groups")
                    for number, key in sorted(demos):
                        found.append(_Episode(path, f"data/{key}", number, "robomimic"))
                elif isinstance(f.get("action"), h5py.Dataset) or isinstance(f.get("actions"), h5py.Dataset):
                    m = EPISODE_FILE.search(path.stem)
                    found.append(_Episode(path, "/", int(m.group(1)) if m else None, "aloha"))
                else:
                    raise _NotDemos("has neither data/demo_N/actions (robomimic) nor /action (ALOHA)")
        except _NotDemos as exc:
            if len(files) == 1:
                raise BadInput(path, str(exc)) from None
            findings.append(Finding("stray_file", WARNING, f"{rel} {exc}; ignored", scope="file", file=rel))
        except OSError as exc:
            if len(files) == 1:
                raise BadInput(path, f"cannot be read as HDF5 ({exc})") from None
            findings.append(Finding("unreadable_file", CRITICAL,
                                    f"{rel} cannot be read as HDF5 ({exc}); its episodes are missing",
                                    scope="file", file=rel))
    return found


class _NotDemos(Exception):
    pass


def _env_args(path: Path, h5py) -> dict:
    """``data.attrs.env_args`` of one file, parsed ({} where absent or unreadable)."""
    try:
        with h5py.File(path, "r") as f:
            raw = f["data"].attrs.get("env_args") if "data" in f else None
    except OSError:
        return {}
    try:
        env = json.loads(raw) if raw is not None else {}
    except (TypeError, json.JSONDecodeError):
        return {}
    return env if isinstance(env, dict) else {}


def _env_name(files: list[Path], h5py) -> str | None:
    """The simulator's environment name where the files record one (Isaac Lab: Isaac-Stack-Cube-…)."""
    return next((str(e["env_name"]) for e in (_env_args(p, h5py) for p in files[:1]) if e.get("env_name")), None)


def _fps(requested, files: list[Path], layout: str, h5py, findings: list[Finding]) -> float:
    if requested:
        return float(requested)
    for path in files:
        env = _env_args(path, h5py)
        freq = (env.get("env_kwargs") or {}).get("control_freq")
        if isinstance(freq, int | float) and freq > 0:
            return float(freq)
    assumed = ALOHA_FPS if layout == "aloha" else ROBOMIMIC_FPS
    findings.append(Finding("fps_unknown", WARNING,
                            f"no control frequency is stored (env_args has no control_freq); assumed {assumed:g} Hz "
                            "and timestamps = frame / fps: pass --fps to set it"))
    return assumed


def _check_file_totals(files: list[Path], episodes: list[_Episode], lengths: dict, h5py, root: Path,
                       findings: list[Finding]) -> None:
    """``data.attrs.total`` against the frames present, and gaps in the demo numbering, per file."""
    for path in files:
        mine = [e for e in episodes if e.file == path and e.layout == "robomimic"]
        if not mine:
            continue
        rel = str(path.relative_to(root)) if path != root else path.name
        with h5py.File(path, "r") as f:
            total = f["data"].attrs.get("total")
        present = sum(lengths.get((e.file, e.group), 0) for e in mine)
        if total is not None and int(total) != present:
            findings.append(Finding("metadata", WARNING,
                                    f"{rel}: data.attrs.total declares {int(total)} frames; the demos hold {present} "
                                    "(demos deleted after recording?)", file=rel))
        numbers = [e.number for e in mine]
        missing = sorted(set(range(min(numbers), max(numbers) + 1)) - set(numbers))
        if missing:
            shown = ", ".join(f"demo_{n}" for n in missing[:8]) + (" …" if len(missing) > 8 else "")
            findings.append(Finding("missing_episodes", INFO,
                                    f"{rel}: demo numbering skips {len(missing)} key(s): {shown}", file=rel))


def read_episodes(jobs: list[tuple]) -> list[tuple]:
    """A map step (the engine may run it on shards of demos): each job (episode, index, rel, keys)
    read into ("ok", record, features, images, chosen) with what it found of the file's layout, or
    ("unreadable", message) for an OSError, or ("bad", path, message) for a demo calibra cannot use."""
    h5py = _h5py()
    out = []
    for ep, index, rel, action_key, state_key, obs_key_pos, obs_key_quat in jobs:
        features, images, chosen = {}, set(), {}
        try:
            record = _read_episode(ep, index, rel, h5py, action_key, state_key, obs_key_pos, obs_key_quat,
                                   features, images, chosen)
        except OSError as exc:
            out.append(("unreadable", str(exc)))
            continue
        except BadInput as exc:
            out.append(("bad", str(exc.path), exc.problem))
            continue
        out.append(("ok", record, features, images, chosen))
    return out


def land(root: Path, source: str, steps_dir: Path, action_key: str | None = None, state_key: str | None = None,
         fps: float | None = None, obs_key_pos: str | None = None, obs_key_quat: str | None = None,
         on_step=None, mapper=None):
    """Stream an HDF5 file or folder into ``steps_dir``; raise BadInput when it cannot be used. A
    ``mapper`` (the Ray engine's) reads shards of demos as tasks; the episodes are written here, in
    order, so the numbering and the files are the same as without it."""
    h5py = _h5py()
    root = Path(root)
    files = _files(root)
    if not files:
        raise BadInput(root, "holds no .hdf5 / .h5 file")
    base = root if root.is_dir() else root.parent
    findings: list[Finding] = []
    episodes = _episodes(files, h5py, findings, base)
    if not episodes:
        raise BadInput(root, "no file holds demonstrations (data/demo_N/actions or /action)")
    layout = "aloha" if all(e.layout == "aloha" for e in episodes) else "robomimic"
    rate = _fps(fps, files, layout, h5py, findings)
    numbers = [e.number for e in episodes]
    # The demo key's / file name's number is the episode index, unless numbers repeat across files.
    use_numbers = None not in numbers and len(set(numbers)) == len(numbers)
    writer = canonical.StepsWriter(steps_dir, rate)
    features: dict[str, Feature] = {}
    images: set[str] = set()
    lengths: dict = {}
    chosen: dict[str, str | None] = {}
    failed = 0
    jobs = [(ep, ep.number if use_numbers else i, str(ep.file.relative_to(base)), action_key, state_key,
             obs_key_pos, obs_key_quat) for i, ep in enumerate(episodes)]
    for (ep, index, rel, *_), outcome in sharded.outcomes(jobs, read_episodes, mapper, on_step,
                                                           lambda job: job[0].file.name):
        if outcome[0] == "unreadable":
            findings.append(Finding("unreadable_episode", CRITICAL, f"{rel}:{ep.group} cannot be read ({outcome[1]})",
                                    scope="episode", episode_index=index, file=rel))
            continue
        if outcome[0] == "bad":
            raise BadInput(outcome[1], outcome[2])
        _, record, found_features, found_images, found_chosen = outcome
        for name, feature in found_features.items():  # the first demo to name a feature describes it
            features.setdefault(name, feature)
        images.update(found_images)
        for role, name in found_chosen.items():
            chosen.setdefault(role, name)
        lengths[(ep.file, ep.group)] = len(record.action)
        failed += record.success is False
        if record.declared_length is not None and record.declared_length != len(record.action):
            findings.append(Finding("episode_length", WARNING,
                                    f"num_samples declares {record.declared_length} frames; the demo holds "
                                    f"{len(record.action)}", scope="episode", episode_index=index, file=rel))
        writer.add(record)
    if on_step:
        on_step("landing", done=len(episodes), total=len(episodes))
    _check_file_totals(files, episodes, lengths, h5py, base, findings)
    if failed:
        findings.append(Finding("failed_demos", INFO,
                                f"{failed} of {len(episodes)} demos are marked success=False"))
    notes = []
    if chosen.get("state") is None:
        notes.append("state: none found; state metrics will be empty (name one with --state-key)")
    elif not state_key and not obs_key_pos:
        notes.append(f"state: using '{chosen['state']}'")
    try:
        return canonical.build_landing(
            writer, source=source, root=root, format=NAME, format_version=layout, robot=None,
            features=list(features.values()) + [Feature(n, "uint8", [], "image") for n in sorted(images)],
            action_key=chosen["action"], state_key=chosen.get("state"), key_notes=notes,
            image_columns=sorted(images), findings=findings,
            declared={"total_episodes": len(episodes), "env_name": _env_name(files, h5py)},
        )
    except ValueError:
        raise BadInput(root, "holds no demonstration with frames") from None


def _read_episode(ep: _Episode, index: int, rel: str, h5py, action_key, state_key, obs_key_pos, obs_key_quat,
                  features: dict, images: set, chosen: dict) -> canonical.EpisodeRecord:
    with h5py.File(ep.file, "r") as f:
        group = f[ep.group]
        action_path = action_key or ("actions" if "actions" in group else "action")
        if action_path not in group or not isinstance(group[action_path], h5py.Dataset):
            raise BadInput(f"{ep.file}", f"{ep.group.rstrip('/')}/ has no '{action_path}' dataset (no actions)")
        n = group[action_path].shape[0]
        available, image_names = _per_step_datasets(group, n, h5py)
        images.update(image_names)
        where = f"{ep.file}:{ep.group}"
        if obs_key_pos or obs_key_quat:
            parts = [_pick(k, (), available, "obs-key", where) for k in (obs_key_pos, obs_key_quat) if k]
            state = np.concatenate([available[p][()].reshape(n, -1) for p in parts], axis=1)
            state_name = "+".join(parts)
            used = set(parts)
        else:
            candidates = ALOHA_STATE_KEYS if ep.layout == "aloha" else ROBOMIMIC_STATE_KEYS
            state_name = _pick(state_key, candidates, available, "state", where)
            state = available[state_name][()].reshape(n, -1) if state_name else None
            used = {state_name} if state_name else set()
        action = group[action_path][()].reshape(n, -1)
        chosen.setdefault("action", action_path)
        chosen.setdefault("state", state_name)
        features.setdefault(action_path, canonical.vector_feature(action_path, action, "action"))
        if state is not None:
            features.setdefault(state_name, canonical.vector_feature(state_name, state, "state"))
        extras = {}
        for name, dset in available.items():
            if name == action_path or name in used:
                continue
            values = dset[()]
            extras[name.replace("/", ".")] = values
            features.setdefault(name, canonical.vector_feature(name, values, "numeric"))
        attrs = group.attrs
        declared = attrs.get("num_samples")
        success = attrs.get("success")
    return canonical.EpisodeRecord(
        episode_index=index, action=action, state=state, extras=extras, source_file=f"{rel}:{ep.group}",
        declared_length=int(declared) if declared is not None else None,
        success=bool(success) if success is not None else None,
    )
