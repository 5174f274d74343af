"""Benchmark of design studies on Dask: 2 workers against 1, overhead and transfer per task.

Run ``python benchmarks/bench_studies.py``.

Pass ``--quick`` for a small sweep on the 2-worker cluster only.
"""

from __future__ import annotations

import sys

from loadersim.bench import format_table
from loadersim.bench.studies import run

if __name__ == "__main__":
    print(format_table(run(quick="--quick" in sys.argv[1:])))
