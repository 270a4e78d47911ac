"""The process keeps its freed memory (rotor_sim.allocator): window-sized temporaries reuse
pages instead of faulting in fresh ones."""

import platform
import subprocess
import sys

import pytest

from rotor_sim.allocator import keep_freed_memory

# Eight 1 MiB arrays made and dropped 40 times: by default glibc trims the 8 MiB heap top
# each time (its trim threshold follows the 1 MiB mmap threshold: 2 MiB) and faults the
# pages in again, 8 x 256 pages a round.
ROUNDS = """
import resource, sys
import numpy as np
if sys.argv[1] == "keep":
    from rotor_sim.allocator import keep_freed_memory
    assert keep_freed_memory()
before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
for _ in range(40):
    arrays = [np.ones(1 << 17) for _ in range(8)]
    del arrays
print(resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before)
"""


def _faults(mode: str) -> int:
    done = subprocess.run([sys.executable, "-c", ROUNDS, mode], capture_output=True,
                          text=True, check=True)
    return int(done.stdout)


@pytest.mark.skipif(platform.libc_ver()[0] != "glibc", reason="mallopt is glibc's")
def test_freed_window_sized_arrays_are_reused_not_faulted_in_again():
    assert keep_freed_memory()
    default, kept = _faults("default"), _faults("keep")
    # default: about 40 x 8 x 256 = 82k faults; kept: the first round's 2k
    assert default > 20_000
    assert kept < default / 10
