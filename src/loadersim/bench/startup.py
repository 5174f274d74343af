"""Start-up (issue 11, item 7): ``import loadersim`` and ``loadersim --help`` against
the bare interpreter (``python -c pass``), each the best of several fresh processes.

Goal: each at most 0.4 s above the bare interpreter measured in the same run.
"""

from __future__ import annotations

import subprocess
import sys
import time

from ._common import Measurement

#: Seconds above ``python -c pass`` that each start-up may take (issue 11, item 7).
GOAL_EXCESS_S = 0.4

#: What each figure starts: ``--help`` as the console script runs it.
COMMANDS = {
    "python -c 'import loadersim'": "import loadersim",
    "loadersim --help": "import sys; from loadersim.cli import main; sys.exit(main(['--help']))",
}


def best_start(code: str, repeat: int) -> float:
    """Best wall-clock time of ``repeat`` fresh ``python -c code`` processes [s]."""
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-c", code], check=True, stdout=subprocess.DEVNULL)
        best = min(best, time.perf_counter() - t0)
    return best


def run(quick: bool = False) -> list[Measurement]:
    repeat = 2 if quick else 5
    bare = best_start("pass", repeat)
    rows = []
    for name, code in COMMANDS.items():
        t = best_start(code, repeat)
        rows.append(
            Measurement(
                name=f"start-up: {name}",
                value=t,
                unit="s",
                baseline="python -c pass (the bare interpreter)",
                baseline_value=bare,
                goal=f"<= {GOAL_EXCESS_S:g} s above the bare interpreter",
                note=f"{t - bare:+.3f} s over the bare interpreter; best of {repeat} runs",
            )
        )
    return rows
