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


#: Modules that building the parser (what every command does first) must not load: the
#: commands that need them import them when they run, so ``study calibrate`` does not
#: pay for planning's modules, CasADi (symbolic models only) or the package metadata
#: (``--version`` only).
NOT_AT_PARSE = ("study.planning", "study.compensation", "casadi", "importlib.metadata")


def test_building_the_parser_loads_only_what_every_command_needs():
    probe = (
        "import sys; from study.cli import build_parser; build_parser(); "
        f"print(' '.join(m for m in {NOT_AT_PARSE!r} if m in sys.modules))"
    )
    done = subprocess.run(
        [sys.executable, "-c", probe], capture_output=True, text=True, timeout=120, check=True
    )
    assert done.stdout.split() == [], done.stdout
