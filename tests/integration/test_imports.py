"""The command line's imports stay light: importing ``scipy.optimize`` alone costs 0.3 s.

Whole-process speed (``benchmarks/bench_cli.py``) depends on what ``study`` imports at
start; this pins the structural part of it (which modules load), not a wall time.
"""

from __future__ import annotations

import subprocess
import sys

#: Modules a plain ``study calibrate --method lm`` must not load at import.
HEAVY = ("scipy.optimize", "matplotlib", "meshcat", "deap.tools._hypervolume")


def test_importing_the_cli_loads_no_heavy_module():
    probe = f"import sys, study.cli; print(' '.join(m for m in {repr(HEAVY)} if m in sys.modules))"
    done = subprocess.run(
        [sys.executable, "-c", probe], capture_output=True, text=True, timeout=120, check=True
    )
    assert done.stdout.split() == [], done.stdout
