"""Live operation: compute per cycle, latency, deadline misses, 10 % loss, each beside a baseline.

Run with ``python benchmarks/bench_live.py [--quick]`` (or ``loadersim bench live``).
"""

import sys

from loadersim.bench import format_table
from loadersim.bench.live import run

if __name__ == "__main__":
    print(format_table(run(quick="--quick" in sys.argv)))
