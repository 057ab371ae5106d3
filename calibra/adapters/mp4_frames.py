"""How many frames an MP4 file's video track holds, from its sample table: the box headers are
walked by seeking (the frames in mdat are skipped, never read) and only the moov box is read."""

import struct
from pathlib import Path

CONTAINERS = {b"moov", b"trak", b"mdia", b"minf", b"stbl"}


def _boxes(data: bytes, start: int = 0, end: int | None = None):
    """(type, payload start, payload end) of each box in ``data[start:end]``."""
    end = len(data) if end is None else end
    at = start
    while at + 8 <= end:
        size, kind = struct.unpack(">I4s", data[at:at + 8])
        head = 8
        if size == 1:
            if at + 16 > end:
                return
            size, head = struct.unpack(">Q", data[at + 8:at + 16])[0], 16
        elif size == 0:
            size = end - at
        if size < head:
            return
        yield kind, at + head, min(at + size, end)
        at += size


def _moov(path: Path) -> bytes | None:
    """The moov box's payload, found by seeking from one top-level box header to the next."""
    with open(path, "rb") as fh:
        fh.seek(0, 2)
        total = fh.tell()
        at = 0
        while at + 8 <= total:
            fh.seek(at)
            header = fh.read(16)
            size, kind = struct.unpack(">I4s", header[:8])
            head = 8
            if size == 1:
                size, head = struct.unpack(">Q", header[8:16])[0], 16
            elif size == 0:
                size = total - at
            if size < head:
                return None
            if kind == b"moov":
                fh.seek(at + head)
                return fh.read(size - head)
            at += size
    return None


def _video_track_samples(moov: bytes) -> int | None:
    for kind, start, end in _boxes(moov):
        if kind != b"trak":
            continue
        handler, samples = None, None
        stack = [(start, end)]
        while stack:
            s, e = stack.pop()
            for k, ps, pe in _boxes(moov, s, e):
                if k in CONTAINERS:
                    stack.append((ps, pe))
                elif k == b"hdlr" and pe - ps >= 12:
                    handler = moov[ps + 8:ps + 12]
                elif k == b"stsz" and pe - ps >= 12:
                    samples = struct.unpack(">I", moov[ps + 8:ps + 12])[0]
        if handler == b"vide":
            return samples
    return None


def video_frames(path: Path) -> int | None:
    """Frames in the first video track of ``path``; None where the file holds no readable sample
    table (a fragmented MP4, another container, a damaged file)."""
    try:
        moov = _moov(Path(path))
    except (OSError, struct.error):
        return None
    if moov is None:
        return None
    try:
        samples = _video_track_samples(moov)
    except struct.error:
        return None
    return samples or None
