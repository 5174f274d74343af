"""Progress of a long stage on standard error: a bar on a terminal, a line elsewhere.

On a terminal a stage with something to count shows a tqdm bar that goes away when
it is done. When standard error is not a terminal (a pipe, a log file, CI), a bar
would show nothing until the end, so each stage prints one line when it is done::

    sweep f_gr: 40 cut-offs done in 3.1 s
    generate: 36000 samples done in 1.2 s

Standard output is flushed first, so that a run piped into one file (``2>&1``) reads
in order. A stage that fails or is interrupted prints nothing: the error's one line
says what happened.
"""

from __future__ import annotations

import sys
import time

__all__ = ["Stage", "tracked"]


class Stage:
    """One stage of a run, as a context manager; ``update(n)`` counts its progress.

    Parameters
    ----------
    desc : str
        What the stage does, as the bar and the line name it ("sweep f_gr").
    total : int, optional
        How many ``unit`` the stage will count (the bar's length).
    unit : str, optional
        What ``update`` counts, singular ("cut-off"); None: nothing to count, so no
        bar on a terminal, and the line says only how long the stage took.
    enabled : bool
        False: no bar and no line.
    unit_scale : bool
        The bar shows large counts as 36.0k.
    """

    def __init__(
        self,
        desc: str,
        *,
        total: int | None = None,
        unit: str | None = None,
        enabled: bool = True,
        unit_scale: bool = False,
    ) -> None:
        self.desc, self.total, self.unit, self.enabled = desc, total, unit, enabled
        self.unit_scale = unit_scale
        self.count = 0
        self._bar = None
        self._t0 = 0.0

    def __enter__(self) -> Stage:
        self._t0 = time.perf_counter()
        if self.enabled and self.unit is not None and _on_terminal():
            from tqdm import tqdm

            self._bar = tqdm(
                total=self.total,
                desc=self.desc,
                unit=f" {self.unit}",
                unit_scale=self.unit_scale,
                leave=False,
                file=sys.stderr,
            )
        return self

    def update(self, n: int = 1) -> None:
        """Count ``n`` more units done."""
        self.count += n
        if self._bar is not None:
            self._bar.update(n)

    def __exit__(self, kind, exc, tb) -> None:
        if self._bar is not None:
            self._bar.close()
        elif self.enabled and kind is None and not _on_terminal():
            seconds = time.perf_counter() - self._t0
            what = "" if self.unit is None else f"{self.count} {_plural(self.unit, self.count)} "
            sys.stdout.flush()
            print(f"{self.desc}: {what}done in {seconds:.1f} s", file=sys.stderr, flush=True)


def tracked(iterable, desc: str, *, unit: str, total: int | None = None, enabled: bool = True):
    """Yield the items of ``iterable``, counting each one as a :class:`Stage` named ``desc``.

    ``total`` defaults to ``len(iterable)`` where it has one. A consumer that stops
    early ends the stage without its line.
    """
    if total is None and hasattr(iterable, "__len__"):
        total = len(iterable)
    with Stage(desc, total=total, unit=unit, enabled=enabled) as stage:
        for item in iterable:
            yield item
            stage.update()


def _on_terminal() -> bool:
    isatty = getattr(sys.stderr, "isatty", None)
    return bool(isatty and isatty())


def _plural(unit: str, n: int) -> str:
    return unit if n == 1 else unit + "s"
