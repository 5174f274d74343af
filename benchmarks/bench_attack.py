"""The live loop under attack on its dashboard: deadline misses, stalls and memory,
each beside the same run without the attack.

Run with ``python benchmarks/bench_attack.py [--quick]`` (or ``loadersim bench attack``).
"""

import sys

from loadersim.bench import format_table
from loadersim.bench.attack import run

if __name__ == "__main__":
    print(format_table(run(quick="--quick" in sys.argv)))
