"""Hugging Face Hub IDs: download meta/ and data/ Parquet only (never videos/), then read as LeRobot.

``lerobot/pusht``, ``hf://lerobot/pusht`` and ``hf://datasets/lerobot/pusht`` all name the same
dataset; ``@revision`` may follow. The Hub cache and ``HF_HUB_OFFLINE`` are huggingface-hub's own.
"""

import os
import re
from pathlib import Path

from calibra.errors import BadInput

# What a landing needs from a Hub dataset repo: never videos/ or images/.
ALLOW_PATTERNS = ["meta/*", "data/*"]
_ID = re.compile(r"^(?:hf://)?(?:datasets/)?(?P<repo>[\w.-]+/[\w.-]+)(?:@(?P<rev>[\w./-]+))?$")


def parse_hub_id(source: str) -> tuple[str, str | None] | None:
    """(repo_id, revision) when ``source`` reads as a Hub dataset ID, else None."""
    m = _ID.match(source)
    if not m or (not source.startswith("hf://") and Path(source).exists()):
        return None
    return m.group("repo"), m.group("rev")


def _offline() -> bool:
    return os.environ.get("HF_HUB_OFFLINE", "").strip().upper() in {"1", "ON", "YES", "TRUE"}


def download(source: str, repo_id: str, revision: str | None = None) -> tuple[Path, str]:
    """Fetch (or find in the cache) the Parquet part of a Hub dataset; return (folder, commit)."""
    from huggingface_hub import snapshot_download
    from huggingface_hub.errors import (
        GatedRepoError,
        HfHubHTTPError,
        LocalEntryNotFoundError,
        RepositoryNotFoundError,
        RevisionNotFoundError,
    )

    try:
        path = Path(snapshot_download(
            repo_id, repo_type="dataset", revision=revision, allow_patterns=ALLOW_PATTERNS,
            # Read at call time: huggingface-hub reads them once, when it is first imported.
            cache_dir=os.environ.get("HF_HUB_CACHE") or None,
            endpoint=os.environ.get("HF_ENDPOINT") or None,
            local_files_only=_offline(),
        ))
    except LocalEntryNotFoundError:
        raise BadInput(source, "is not in the Hugging Face cache and the Hub cannot be reached "
                               "(HF_HUB_OFFLINE is set, or there is no network); download it once online") from None
    except (RepositoryNotFoundError, GatedRepoError):
        raise BadInput(source, "no such dataset on the Hugging Face Hub, or it is gated "
                               "(log in with `hf auth login`)") from None
    except RevisionNotFoundError:
        raise BadInput(source, f"the Hub dataset has no revision '{revision}'") from None
    except HfHubHTTPError as exc:
        raise BadInput(source, f"the Hub refused the download ({exc})") from None
    return path, path.name
