"""Benchmark of model-predictive cueing: one MPC step's QP, warm-started and cold.

Run ``python benchmarks/bench_cueing.py``.

Pass ``--quick`` for a 10 s ride.
"""

from __future__ import annotations

import sys

from loadersim.bench import format_table
from loadersim.bench.cueing import run

if __name__ == "__main__":
    print(format_table(run(quick="--quick" in sys.argv[1:])))
