"""Image and video bytes are never read to compute metrics.

The proof: a dataset whose image column is huge, and then whose image column chunks are
overwritten with garbage on disk, audits to exactly the same result as the same dataset with no
image column at all. Any read of those bytes would fail. Memory is measured in
experiments/bench_audit.py, not here.
"""

import pyarrow.parquet as pq
import pytest

import calibra
from calibra.synth.lerobot_writer import IMAGE_KEY

IMAGE_BYTES = 64 * 1024  # 64 KB a frame: the image column is ~99% of each file


def _wreck_image_chunks(path):
    """Overwrite every column chunk of the image column with 0xFF, leaving the footer intact."""
    meta = pq.ParquetFile(path).metadata
    spans = []
    for rg in range(meta.num_row_groups):
        group = meta.row_group(rg)
        for c in range(group.num_columns):
            col = group.column(c)
            if col.path_in_schema.startswith(IMAGE_KEY):
                start = min(o for o in (col.dictionary_page_offset, col.data_page_offset) if o is not None)
                spans.append((start, col.total_compressed_size))
    assert spans, f"{path} has no image column chunks"
    with open(path, "r+b") as f:
        for start, size in spans:
            f.seek(start)
            f.write(b"\xff" * size)


def _audit(root):
    with calibra.open(root) as ds:
        report = ds.audit()
        rows = ds.sql("SELECT * FROM episode_metrics ORDER BY episode_index").rows()
    return report, rows


def test_huge_then_unreadable_image_column_audits_like_none(make_dataset):
    plain = make_dataset(n_episodes=6, seed=5, name="plain")
    images = make_dataset(n_episodes=6, seed=5, image_bytes=IMAGE_BYTES, name="images")
    files = sorted(images.rglob("*.parquet"))
    assert sum(f.stat().st_size for f in files) > 50 * sum(f.stat().st_size for f in plain.rglob("*.parquet"))
    for f in files:
        _wreck_image_chunks(f)
    with pytest.raises(Exception):  # noqa: B017 - any failure proves the bytes are unreadable
        pq.read_table(files[0], columns=[IMAGE_KEY])

    plain_report, plain_rows = _audit(plain)
    image_report, image_rows = _audit(images)
    assert image_rows == plain_rows
    assert image_report["metrics"] == plain_report["metrics"]
    assert image_report["dataset"]["image_columns"] == [IMAGE_KEY]
    assert plain_report["dataset"]["image_columns"] == []
    # The steps view has no image column to read by mistake.
    with calibra.open(images) as ds:
        assert IMAGE_KEY not in ds.steps.columns
