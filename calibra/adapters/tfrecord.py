"""TFRecord framing: ``uint64 length, uint32 masked crc32c(length), data, uint32 masked crc32c(data)``.

Read record by record, so a shard of any size costs one record's memory. CRCs are checked with the
``crc32c`` package (part of the rlds extra) when it is installed.
"""

import struct
from collections.abc import Iterator
from pathlib import Path

try:
    from crc32c import crc32c as _crc32c
except ImportError:  # checks are skipped, framing is still enforced
    _crc32c = None

_MASK_DELTA = 0xA282EAD8


class DamagedRecord(Exception):
    """The shard ends inside a record, or a record's checksum does not match."""

    def __init__(self, path: Path, index: int, problem: str):
        super().__init__(f"record {index}: {problem}")
        self.path, self.index, self.problem = path, index, problem


def _masked(data: bytes) -> int:
    crc = _crc32c(data)
    return (((crc >> 15) | (crc << 17)) + _MASK_DELTA) & 0xFFFFFFFF


def read_records(path: Path) -> Iterator[bytes]:
    """Every record of a TFRecord file in order; raises DamagedRecord where the file is damaged."""
    with open(path, "rb") as fh:
        index = 0
        while True:
            header = fh.read(12)
            if not header:
                return
            if len(header) < 12:
                raise DamagedRecord(path, index, "the file ends inside a record header (truncated)")
            length, length_crc = struct.unpack("<QI", header)
            if _crc32c is not None and _masked(header[:8]) != length_crc:
                raise DamagedRecord(path, index, "the length checksum does not match (not a TFRecord, or damaged)")
            data = fh.read(length)
            footer = fh.read(4)
            if len(data) < length or len(footer) < 4:
                raise DamagedRecord(path, index, "the file ends inside a record (truncated)")
            if _crc32c is not None and _masked(data) != struct.unpack("<I", footer)[0]:
                raise DamagedRecord(path, index, "the data checksum does not match (damaged)")
            yield data
            index += 1


def write_records(path: Path, records) -> None:
    """Write ``records`` (bytes) as a TFRecord file (needs the crc32c package)."""
    if _crc32c is None:
        raise ImportError("writing TFRecord files needs the crc32c package")
    with open(path, "wb") as fh:
        for data in records:
            header = struct.pack("<Q", len(data))
            fh.write(header + struct.pack("<I", _masked(header)) + data + struct.pack("<I", _masked(data)))
