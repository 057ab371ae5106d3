"""Write the shipped reference profiles: `calibra profile` on every dataset in ../shared/data.

Each dataset gets a profile named after its folder, with the control mode its actions have
(joint-position targets, or end-effector deltas read as velocity commands) and the options its
format needs. Prints one JSON document: name -> path, episodes, or the error.

    python experiments/make_references.py --data ../shared/data --out-dir references
"""

import argparse
import json
import subprocess
import sys
from pathlib import Path

# folder -> (control mode, extra options, description[, the file or folder inside it to profile])
DATASETS = {
    "lerobot_v30_so101_record_test": ("position", [], "SO-101 follower arm, teleoperated, LeRobot v3.0, 30 fps"),
    "lerobot_v30_reachy2_apple_storage": ("position", [], "Pollen Reachy2, real, LeRobot v3.0, 30 fps"),
    "lerobot_v30_seeed_rebot_b601": ("position", [], "Seeed reBot B601 arm, one episode, LeRobot v3.0, 30 fps"),
    "lerobot_v30_piper_act_grape": ("position", [], "AgileX Piper led by an SO-101 arm, LeRobot v3.0, 15 fps"),
    "lerobot_v30_piper_smolvla_carrot_mango": ("position", [], "AgileX Piper, truncated (19 of 105 episodes), 15 fps"),
    "lerobot_v30_lingzu_bimanual_open50": ("position", [], "bimanual humanoid upper body with hands, 30 fps"),
    "lerobot_v21_unitree_g1_inspire": ("position", [], "Unitree G1 with Inspire hands, LeRobot v2.1, 30 fps"),
    "lerobot_v21_so101_bimanual_cloth": ("position", [], "two SO-101 arms folding cloth, wall-clock timestamps"),
    # The Isaac Lab folders also hold generated, failed and annotated copies of the demos: the
    # reference is the recorded dataset.hdf5 alone (the file the README audits).
    "isaaclab_hdf5_franka_stack_cube": ("velocity", [], "Isaac Lab Franka cube stacking, IK-relative actions, sim, "
                                                        "the 10 recorded demos", "datasets/dataset.hdf5"),
    "isaaclab_hdf5_indy7_reach": ("velocity", [], "Isaac Lab Indy7 reaching, IK-relative actions, sim, "
                                                  "the 100 recorded demos", "datasets/dataset.hdf5"),
    "rlds_bridge_v2_octo_debug": ("velocity", ["--fps", "5"], "BridgeData V2 debug subset (WidowX), 10-step episodes"),
    "mcap_franka_fr3_lbx_teach": ("position", [], "Franka FR3 teleop software test recordings (not a real demo)"),
    "mcap_rosbag2_sensor_msgs_testbag": ("position", ["--action-topic", "/joint_state"],
                                         "rosbag2 test publisher's JointState (synthetic, not a demo)"),
}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", type=Path, default=Path("../shared/data"))
    parser.add_argument("--out-dir", type=Path, default=Path("references"))
    parser.add_argument("--workspace", type=Path, default=None)
    args = parser.parse_args()
    report = {}
    for folder, (mode, options, description, *inside) in DATASETS.items():
        source = args.data / folder / (inside[0] if inside else "")
        if not source.exists():
            report[folder] = {"error": "absent"}
            continue
        cmd = [sys.executable, "-m", "calibra", "profile", str(source), "--name", folder, "--control-mode", mode,
               "--description", description, "--out-dir", str(args.out_dir), "--json", *options]
        if args.workspace:
            cmd += ["--workspace", str(args.workspace)]
        p = subprocess.run(cmd, capture_output=True, text=True)
        if p.returncode != 0:
            report[folder] = {"error": p.stderr.strip()[-500:]}
            continue
        out = json.loads(p.stdout)
        report[folder] = {"path": out["path"], "n_episodes": out["n_episodes"], "n_frames": out["n_frames"]}
    print(json.dumps(report, indent=2))


if __name__ == "__main__":
    main()
