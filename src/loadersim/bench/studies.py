"""Benchmark of design studies on Dask (issue 17): speed-up, overhead per task, transfer.

* The speed-up of an embedded local cluster of 2 workers against 1 worker on the same
  design sweep (80 designs x 6 seeded rides of 60 s at 200 Hz: 480 pairs), each cluster
  started and warmed up (each worker has planned a pair: imports and compiled kernels
  loaded) before the clock starts; the start-up is reported on its own. The goal: at
  least 1.7x on a 2-core machine. The serial in-process path is timed beside it, and
  each cluster's table is checked to be the serial one bit for bit. ``quick``: 6 designs
  x 2 rides of 10 s, the 2-worker cluster only, against the serial path.
* The CPU per pair (this process and its workers) on 2 workers, 1 worker and in this
  process, and from it the speed-up with a core for each worker (projected): on a
  shared machine the kernel shares the CPU between sessions, not processes.
* The overhead per task: an empty task through the 2-worker cluster (one Dask task
  each) against the same call in this process.
* The transfer per task: the pickled bytes of one pair's arguments and of its result,
  beside the pair's compute time; and what each worker receives once (the logs).

The designs are the reference design with its cab's mass and inertia scaled by 0.8 to
1.6; the rides are the default scenario with seeds 1, 2, ...
"""

from __future__ import annotations

import os
import pickle
import time
from contextlib import ExitStack

import numpy as np

from ..mechanism.geometry import Mechanism
from ..motion.ride import generate
from ..studies.cluster import Cluster, Runner
from ..studies.design_sweep import design_sweep, plan_pair, sweep_inputs, sweep_tasks
from ._common import Measurement, timed

__all__ = ["run"]

#: (designs, logs, log duration [s], sweep repeats, empty tasks) of each mode.
SIZES = {False: (80, 6, 60.0, 3, 400), True: (6, 2, 10.0, 1, 100), "smoke": (2, 2, 2.0, 1, 20)}


def cab_designs(n: int) -> list[Mechanism]:
    """The reference design with its cab's mass and inertia scaled by 0.8 ... 1.6."""
    ref = Mechanism.reference().to_dict()
    out = []
    for f in np.linspace(0.8, 1.6, n):
        inertia = (np.asarray(ref["platform"]["inertia_kg_m2"]) * f).tolist()
        platform = {"mass_kg": ref["platform"]["mass_kg"] * f, "inertia_kg_m2": inertia}
        out.append(Mechanism.from_dict({**ref, "name": f"cab x{f:.3f}", "platform": platform}))
    return out


def _empty(shared, task):
    """A task that does nothing: what running a task costs."""
    return task


def _start(stack: ExitStack, workers: int, designs, logs) -> dict:
    """Start a cluster of ``workers`` (kept open by ``stack``) and warm it up: each
    worker plans a pair or two (imports, compiled kernels from the cache) [s]."""
    t0 = time.perf_counter()
    runner = stack.enter_context(Runner(Cluster(workers=workers)))
    start = time.perf_counter() - t0
    t0 = time.perf_counter()
    design_sweep(designs[: 2 * workers], logs[:1], cluster=runner, chunk=1)
    return {"runner": runner, "start": start, "warm": time.perf_counter() - t0}


def _cpu_s() -> float:
    """CPU time [s] (user + system) of this process and every process below it (the
    clusters' nannies and workers)."""
    import psutil  # a dependency of Dask's distributed

    me = psutil.Process()
    total = 0.0
    for p in [me, *me.children(recursive=True)]:
        try:
            t = p.cpu_times()
        except psutil.Error:  # ended meanwhile
            continue
        total += t.user + t.system
    return total


def _timings(where: dict, designs, logs, repeat: int) -> tuple[dict, dict, dict]:
    """Best time [s] of ``repeat`` sweeps on each of ``where`` (name -> cluster), taken in
    turn (a change of the machine's load falls on all alike); the last tables kept; and
    the cores the best run received (CPU seconds of this process and its workers per
    second): on a shared machine the kernel gives a session's processes together a share
    (autogroup), so two workers may get no more than one."""
    best = dict.fromkeys(where, float("inf"))
    cores, tables = {}, {}
    for _ in range(repeat):
        for name, cluster in where.items():
            c0, t0 = _cpu_s(), time.perf_counter()
            tables[name] = design_sweep(designs, logs, cluster=cluster)
            dt = time.perf_counter() - t0
            if dt < best[name]:
                best[name], cores[name] = dt, (_cpu_s() - c0) / dt
    return best, tables, cores


def _empty_tasks(runner, n: int) -> float:
    """Wall time per task [s] of ``n`` empty tasks, one Dask task each."""
    t0 = time.perf_counter()
    runner.map(_empty, range(n), chunk=1)
    return (time.perf_counter() - t0) / n


def _transfer(designs, logs) -> dict:
    """Pickled bytes: one pair's task and result, a chunk's tasks, the shared logs."""
    shared = sweep_inputs(logs)
    tasks = sweep_tasks(designs[:1], len(logs))
    return {
        "task": len(pickle.dumps(tasks[:1])),
        "chunk": len(pickle.dumps(tasks)),  # one design on every log: its dict once
        "result": len(pickle.dumps(plan_pair(shared, tasks[0]))),
        "shared": len(pickle.dumps(shared)),
    }


def _same(a, b) -> bool:
    return a.values.tobytes() == b.values.tobytes() and a.errors == b.errors


def run(quick: bool = False, smoke: bool = False) -> list[Measurement]:
    """The design sweep on 1 and 2 workers and in this process; overhead and transfer.

    ``smoke``: the smallest sizes that still run every code path (the test suite's smoke
    test, tests/bench): 2 designs x 2 rides of 2 s, as ``quick`` otherwise."""
    n_designs, n_logs, duration, repeat, n_empty = SIZES["smoke" if smoke else quick]
    quick = quick or smoke
    designs = cab_designs(n_designs)
    logs = [generate(duration=duration, seed=s) for s in range(1, n_logs + 1)]
    load = "load average {:.2f} {:.2f} {:.2f}".format(*os.getloadavg())
    design_sweep(designs[:1], logs[:1], cluster=Cluster(workers=0))  # kernels loaded
    with ExitStack() as stack:
        two = _start(stack, 2, designs, logs)
        one = None if quick else _start(stack, 1, designs, logs)
        where = {"serial": Cluster(workers=0), "two": two["runner"]}
        if one is not None:
            where["one"] = one["runner"]
        best, tables, cores = _timings(where, designs, logs, repeat)
        two["empty"] = _empty_tasks(two["runner"], n_empty)
    same = all(_same(tables[k], tables["serial"]) for k in where)
    pairs = n_designs * n_logs
    per_pair = best["serial"] / pairs
    work = (f"{n_designs} designs x {n_logs} rides of {duration:g} s at 200 Hz ({pairs} pairs, "
            f"{per_pair * 1e3:.1f} ms a pair in this process; best of {repeat}, in turn); "
            f"tables identical to the serial one: {'yes' if same else 'NO'}; {load} at "
            "the start; cores received (CPU s per s, this process and its workers): "
            + ", ".join(f"{k} {v:.2f}" for k, v in cores.items()))  # fmt: skip
    serial = {"baseline": "the same sweep in this process (serial)",
              "baseline_value": best["serial"]}  # fmt: skip
    rows = [_speedup(best, work)]
    cpu = {k: best[k] * cores[k] / pairs for k in best}  # CPU s per pair, workers included
    if one is not None:
        rows.append(Measurement(
            name="CPU per pair, 2 workers (this process and its workers)",
            value=cpu["two"], unit="s",
            baseline="the same in this process (serial)", baseline_value=cpu["serial"],
            note=f"1 worker: {cpu['one'] * 1e3:.1f} ms; the speed-up with a core for each "
            f"worker (a machine to itself), 2 x {cpu['one'] * 1e3:.1f} / "
            f"{cpu['two'] * 1e3:.1f}: {2 * cpu['one'] / cpu['two']:.2f}x (projected)",
        ))  # fmt: skip
        rows += [
            Measurement(name="design sweep, 1 worker (embedded local cluster)",
                        value=best["one"], unit="s", **serial,
                        note="what Dask costs at one worker: transfer and scheduling"),
            Measurement(name="design sweep, 2 workers, against this process",
                        value=best["two"], unit="s", **serial),
        ]  # fmt: skip
    rows += [
        Measurement(
            name="cluster start-up, 2 workers (not in the times above)",
            value=two["start"] + two["warm"], unit="s",
            note=f"start {two['start']:.2f} s, then each worker's first pairs (imports, "
            f"kernels from the cache) {two['warm']:.2f} s"
            + ("" if one is None else f"; 1 worker: {one['start'] + one['warm']:.2f} s"),
        ),
        _overhead(two["empty"], n_empty),
        _transfer_row(_transfer(designs, logs), per_pair),
    ]  # fmt: skip
    return rows


def _speedup(best: dict, work: str) -> Measurement:
    """2 workers against 1 (``quick``, without the 1-worker cluster: against this process)."""
    quick = "one" not in best
    return Measurement(
        name="design sweep, 2 workers "
        + ("(quick: against this process)" if quick else "against 1 (embedded local cluster)"),
        value=best["two"],
        unit="s",
        baseline="the same sweep "
        + ("in this process (serial)" if quick else "on a local cluster of 1 worker"),
        baseline_value=best["serial" if quick else "one"],
        goal=">= 1.7x against 1 worker" + (" (the full run)" if quick else " on 2 cores"),
        note=work,
    )


def _overhead(per_task: float, n: int) -> Measurement:
    base = timed(lambda: [_empty(None, k) for k in range(n)], 3) / n
    return Measurement(
        name="overhead per task, an empty task on 2 workers",
        value=per_task, unit="s",
        baseline="the same call in this process", baseline_value=base,
        note=f"{per_task * 1e3:.2f} ms a task ({n} tasks, one Dask task each, results "
        f"gathered); in this process {base * 1e6:.2f} us",
    )  # fmt: skip


def _transfer_row(b: dict, per_pair: float) -> Measurement:
    return Measurement(
        name="transfer per task (pickled), one (design, log) pair",
        value=float(b["task"] + b["result"]), unit="B",
        note=f"arguments {b['task']} B (the design's dict), result {b['result']} B, for "
        f"{per_pair * 1e3:.1f} ms of planning ({(b['task'] + b['result']) / per_pair / 1e6:.2f}"
        f" MB per s of work); a chunk of one design on every log {b['chunk']} B; sent "
        f"once per worker: the logs, {b['shared'] / 1e6:.2f} MB",
    )  # fmt: skip
