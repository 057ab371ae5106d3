"""Hugging Face Hub IDs: download meta/ and data/ Parquet only (never videos/), then read as LeRobot;
and the one write calibra makes there, a dataset README's quality card.

``lerobot/pusht``, ``hf://lerobot/pusht`` and ``hf://datasets/lerobot/pusht`` all name the same
dataset; ``@revision`` may follow. The Hub cache and ``HF_HUB_OFFLINE`` are huggingface-hub's own.
"""

import os
import re
import tempfile
from pathlib import Path

from calibra.errors import BadInput, CalibraError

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


def check_push(repo_id: str) -> None:
    """What a push needs, checked before any work and without the network: a valid repo id, a
    token, and the Hub not switched off."""
    from huggingface_hub import get_token
    from huggingface_hub.errors import HFValidationError
    from huggingface_hub.utils import validate_repo_id

    try:
        validate_repo_id(repo_id)
    except HFValidationError:
        raise BadInput(repo_id, "is not a Hub repo id (owner/name: letters, digits, '-', '_', '.')") from None
    if "/" not in repo_id:
        raise BadInput(repo_id, "is not a Hub dataset id: give it as owner/name")
    if _offline():
        raise BadInput(repo_id, "cannot be updated while HF_HUB_OFFLINE is set: unset it to push")
    if not (os.environ.get("HF_TOKEN") or get_token()):
        raise BadInput(repo_id, "pushing needs a Hugging Face token with write access: set HF_TOKEN or run "
                                "`hf auth login`")


def replace_readme(repo_id: str, edit, message: str) -> str:
    """Rewrite a Hub dataset's README.md as ``edit(current_text)`` says; return the commit's URL.

    A repo without a README gets one. Needs write access (``HF_TOKEN`` or ``hf auth login``).
    """
    from huggingface_hub import HfApi
    from huggingface_hub.errors import EntryNotFoundError, HfHubHTTPError, RepositoryNotFoundError

    if _offline():
        raise CalibraError(f"cannot update {repo_id} on the Hub while HF_HUB_OFFLINE is set")
    api = HfApi(endpoint=os.environ.get("HF_ENDPOINT") or None, token=os.environ.get("HF_TOKEN") or None)
    try:
        try:
            with tempfile.TemporaryDirectory() as tmp:
                path = api.hf_hub_download(repo_id, "README.md", repo_type="dataset", local_dir=tmp)
                current = Path(path).read_text(encoding="utf-8")
        except EntryNotFoundError:
            current = ""
        info = api.upload_file(path_or_fileobj=edit(current).encode("utf-8"), path_in_repo="README.md",
                               repo_id=repo_id, repo_type="dataset", commit_message=message)
    except RepositoryNotFoundError:
        raise BadInput(repo_id, "no such dataset on the Hugging Face Hub, or no write access to it") from None
    except HfHubHTTPError as exc:
        raise CalibraError(f"the Hub refused to update {repo_id}'s README ({exc})") from None
    return str(info)
