"""The operator-driven loader: a model step beside its NumPy reference, the live loop with it.

Run with ``python benchmarks/bench_loader.py [--quick]`` (or ``loadersim bench loader``).
"""

import sys

from loadersim.bench import format_table
from loadersim.bench.loader import run

if __name__ == "__main__":
    print(format_table(run(quick="--quick" in sys.argv)))
