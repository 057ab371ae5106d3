"""Benchmark landing throughput and peak memory for generated HDF5 files and an MCAP bag.

Generates, in a scratch folder:

  hdf5_small  robomimic layout, N/4 demos x F frames, 7-D action, 7-D joint_pos, and an
              uncompressed 84x84x3 camera image per frame (about a quarter of the large file)
  hdf5_large  the same with N demos (about 1 GB with the defaults)
  mcap        a ROS 2 bag: JointState state, Float64MultiArray command and a 32x32 mono8 image per
              frame, M episodes x F frames, one bag, episodes split on 5 s gaps

and measures, each command in its own child process (peak memory is that child's ru_maxrss), with
the files' pages evicted from the OS page cache first:

  landing           calibra.engine.landing.land(SOURCE): streaming the source into steps/ Parquet
  calibra_land      `calibra land SOURCE --json`: landing plus every metric materialised
  naive_read        the baseline a quick script is: read every dataset of every demo (h5py) /
                    decode every message (mcap-ros2-support) into memory, compute nothing

Peak memory staying flat from hdf5_small to hdf5_large is what "bounded by one episode" means.
Prints one JSON document.

    python experiments/bench_landing.py --demos 100 --frames 500
"""

import argparse
import shutil
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from _report import emit, machine, params  # noqa: E402
from bench_audit import evict, measure  # noqa: E402  (one way of measuring, shared by the benches)

from calibra.synth import hdf5_writer, mcap_writer, simulate_dataset  # noqa: E402

_LAND = """
import sys
from calibra.engine import landing
kw = {"source_options": {"split_gap_s": 1.0}} if sys.argv[1].endswith(".mcap") else {}
landing.land(sys.argv[1], sys.argv[2], **kw)
"""

_NAIVE_HDF5 = """
import sys, h5py
frames = 0
with h5py.File(sys.argv[1], "r") as f:
    data = {}
    for key in f["data"]:
        demo = f["data"][key]
        data[key] = {name: demo[name][()] for name in ("actions", "obs/joint_pos", "obs/agentview_image")}
        frames += len(data[key]["actions"])
print(frames)
"""

_NAIVE_MCAP = """
import sys
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
with open(sys.argv[1], "rb") as fh:
    msgs = [m for _, _, _, m in make_reader(fh, decoder_factories=[DecoderFactory()]).iter_decoded_messages()]
print(len(msgs))
"""


def generate(scratch: Path, demos: int, frames: int, mcap_episodes: int, seed: int) -> dict[str, Path]:
    out = {}
    for name, n in (("hdf5_small", max(1, demos // 4)), ("hdf5_large", demos)):
        episodes = simulate_dataset(n, frames, 7, 20.0, seed, defects={})
        out[name] = hdf5_writer.write_robomimic(episodes, scratch / f"{name}.hdf5", fps=20.0,
                                                image_shape=(84, 84, 3), compress_images=False, seed=seed)
    episodes = simulate_dataset(mcap_episodes, frames, 7, 50.0, seed, defects={})
    out["mcap"] = mcap_writer.write_bag(episodes, scratch / "bag.mcap", image_shape=(32, 32), seed=seed)
    return out


def frames_in(path: Path, workspace: Path) -> int:
    from calibra.engine import landing

    kw = {"source_options": {"split_gap_s": 1.0}} if path.suffix == ".mcap" else {}
    return landing.land(str(path), workspace, **kw).info["n_frames"]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--demos", type=int, default=100, help="demos in the large HDF5 file")
    parser.add_argument("--frames", type=int, default=500, help="frames per demo / episode")
    parser.add_argument("--mcap-episodes", type=int, default=100, help="episodes in the MCAP bag")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--scratch", type=Path, default=None, help="where to generate (default: a temp folder)")
    parser.add_argument("--out", type=Path, default=None, help="also write the JSON here")
    args = parser.parse_args()

    scratch = args.scratch or Path(tempfile.mkdtemp(prefix="calibra_bench_landing_"))
    scratch.mkdir(parents=True, exist_ok=True)
    started = time.perf_counter()
    sources = generate(scratch, args.demos, args.frames, args.mcap_episodes, args.seed)
    generate_s = time.perf_counter() - started
    results = {}
    for name, path in sources.items():
        n_frames = frames_in(path, scratch / "count_ws")
        row = {"file_mb": path.stat().st_size / 2**20, "frames": n_frames}
        naive = _NAIVE_MCAP if path.suffix == ".mcap" else _NAIVE_HDF5
        for label, cmd in (
            ("landing", [sys.executable, "-c", _LAND, str(path), str(scratch / f"ws_{name}_landing")]),
            ("calibra_land", [sys.executable, "-m", "calibra", "land", str(path), "--json",
                              "--workspace", str(scratch / f"ws_{name}_cli")]
             + (["--split-gap-s", "1"] if path.suffix == ".mcap" else [])),
            ("naive_read", [sys.executable, "-c", naive, str(path)]),
        ):
            evict(path.parent)
            m = measure(cmd)
            if m.get("rc") == 0 and "wall_s" in m:
                m["frames_per_s"] = n_frames / m["wall_s"]
            m.pop("stderr_tail", None)
            row[label] = m
        results[name] = row
    small, large = results["hdf5_small"]["landing"], results["hdf5_large"]["landing"]
    report = {
        "machine": machine(),
        "params": params(args) | {"scratch": str(scratch)},
        "generate_s": generate_s,
        "results": results,
        "landing_peak_rss_growth_small_to_large": large.get("peak_rss_mb", 0) / max(small.get("peak_rss_mb", 1), 1),
        "hdf5_large_file_over_landing_peak_rss": results["hdf5_large"]["file_mb"] / max(large.get("peak_rss_mb", 1), 1),
    }
    emit(report, args.out)
    if args.scratch is None:
        shutil.rmtree(scratch, ignore_errors=True)


if __name__ == "__main__":
    main()
