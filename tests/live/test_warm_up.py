"""The live node's warm-up loads the code the core will run on its costmaps."""

from __future__ import annotations

import subprocess
import sys

_PROBE = """
from ctxnav.live import LiveCore
from ctxnav.live.node import warm_up
from ctxnav.observe.density import block_sats
warm_up(LiveCore(start_config="dwa_v1_a0_b0"))
print(sorted({(str(sig[0].dtype), sig[0].mutable) for sig in block_sats.signatures}))
"""


def test_warm_up_compiles_the_density_kernel_for_read_only_costmaps():
    # the core turns every costmap message into a read-only publication, and numba types a read-only array
    # apart from a writable one: a warm-up on writable arrays would leave the first real costmap to compile.
    # A fresh interpreter, so that no other test's calls have loaded the variant already.
    out = subprocess.run([sys.executable, "-c", _PROBE], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    assert "('int8', False)" in out.stdout.strip().splitlines()[-1]
