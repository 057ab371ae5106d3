"""Hand memory the engine has freed back to the operating system between its steps.

Arrow's memory pool and glibc keep freed pages for reuse; after the frames pass and after
writing the per-episode table they held about 100 MB that no later step reuses (measured on the
1M-frame benchmark), which set the audit's peak. The command gives Arrow glibc's allocator (see
calibra.cli.main), which the trim reaches. Both calls cost well under a millisecond.
"""

from __future__ import annotations

import ctypes
import ctypes.util

from calibra.lazy import pa

_libc_name = ctypes.util.find_library("c")
try:
    _malloc_trim = ctypes.CDLL(_libc_name).malloc_trim if _libc_name else None
except (OSError, AttributeError):  # not glibc (macOS, musl): nothing to trim
    _malloc_trim = None


def release() -> None:
    """Return the free pages of Arrow's memory pool and of the C heap."""
    pa.default_memory_pool().release_unused()
    if _malloc_trim is not None:
        _malloc_trim(0)
