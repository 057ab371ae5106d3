"""LeRobot's on-disk layout: path templates, file names and the feature keys Calibra recognises."""

INFO_PATH = "meta/info.json"
EPISODES_JSONL = "meta/episodes.jsonl"  # v2.0 / v2.1
TASKS_JSONL = "meta/tasks.jsonl"  # v2.0 / v2.1
EPISODES_STATS_JSONL = "meta/episodes_stats.jsonl"  # v2.1
STATS_JSON = "meta/stats.json"
EPISODES_DIR = "meta/episodes"  # v3.0: chunked Parquet, one row per episode
TASKS_PARQUET = "meta/tasks.parquet"  # v3.0
DATA_DIR = "data"

V21_DATA_PATH = "data/chunk-{episode_chunk:03d}/episode_{episode_index:06d}.parquet"
V21_VIDEO_PATH = "videos/chunk-{episode_chunk:03d}/{video_key}/episode_{episode_index:06d}.mp4"
V30_DATA_PATH = "data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet"
V30_VIDEO_PATH = "videos/{video_key}/chunk-{chunk_index:03d}/file-{file_index:03d}.mp4"

CODEBASE_VERSIONS = ("v2.0", "v2.1", "v3.0")

# Canonical column -> feature keys tried in order when the user names none.
ACTION_KEYS = ("action", "actions", "action.joints", "observation.action", "act")
STATE_KEYS = (
    "observation.state",
    "state",
    "observation.qpos",
    "observation.joint_positions",
    "observation.joints",
    "qpos",
    "observation.robot_state",
)
IMAGE_DTYPES = ("image", "video")
# Bookkeeping columns LeRobot writes on every frame; not features of the robot.
INDEX_COLUMNS = ("episode_index", "frame_index", "timestamp", "index", "task_index")
