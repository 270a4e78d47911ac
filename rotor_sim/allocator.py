"""Keep freed memory in the process, so that each diagnostics window reuses its pages.

glibc's malloc maps a block above its threshold (128 KiB at first, raised as blocks are
freed) with mmap, unmaps it on free, and hands the top of its heap back to the kernel
beyond a trim threshold; each fresh block is then faulted in page by page. A 1 s window
of 3 channels at 25.6 kHz is 0.6 MB, and its analysis makes many temporaries of that
size: on this machine (a virtual machine where a minor fault costs 4-5 µs) that was about
1070 faults and 5 ms a window of 25 ms (``benchmarks/diagnostics_speed.py``), 220 with the
thresholds below.
"""

import ctypes

#: mallopt parameters (glibc malloc.h).
M_TRIM_THRESHOLD = -1
M_MMAP_THRESHOLD = -3
#: Blocks up to this size come from the heap (the ceiling of glibc's own dynamic
#: threshold on 64 bits), bytes.
MMAP_THRESHOLD_BYTES = 32 << 20
#: Freed heap memory kept before any is handed back to the kernel, bytes: a process's
#: resident memory may stay up to this much above what it uses.
TRIM_THRESHOLD_BYTES = 256 << 20


def keep_freed_memory() -> bool:
    """Set glibc's mmap and trim thresholds (above) for this process.

    Returns:
        True if both were set; False where the C library is not glibc (nothing changes).
    """
    try:
        mallopt = ctypes.CDLL(None).mallopt  # the C library Python itself links
    except (OSError, AttributeError):
        return False
    mallopt.argtypes = (ctypes.c_int, ctypes.c_int)
    mallopt.restype = ctypes.c_int
    return bool(mallopt(M_MMAP_THRESHOLD, MMAP_THRESHOLD_BYTES)) and bool(
        mallopt(M_TRIM_THRESHOLD, TRIM_THRESHOLD_BYTES))
