"""What the study commands share: where they run (``--workers``, ``--scheduler``)."""

from __future__ import annotations

from typing import TYPE_CHECKING, Annotated

import typer

from ._types import Whole

if TYPE_CHECKING:  # Dask is imported when a study runs, not for --help
    from ..studies.cluster import Cluster

WorkersOption = Annotated[
    int | None,
    typer.Option(
        "--workers",
        click_type=Whole(min=0, max=1024),
        help="Worker processes of the embedded Dask local cluster; 0: run in this process; "
        "default: one per core.",
    ),
]
SchedulerOption = Annotated[
    str | None,
    typer.Option(
        "--scheduler",
        help="Address of an existing Dask scheduler (tcp://host:8786) to run on instead "
        "of the embedded cluster.",
    ),
]


def cluster_from(workers: int | None, scheduler: str | None) -> Cluster:
    """The :class:`~loadersim.studies.cluster.Cluster` of a study's ``--workers`` and
    ``--scheduler`` (they exclude each other)."""
    from ..errors import InputError
    from ..studies.cluster import Cluster

    if scheduler is not None and workers is not None:
        raise InputError(
            f"--workers {workers} with --scheduler {scheduler}: the scheduler's workers run "
            "the study; give one of the two"
        )
    if scheduler is not None and "://" not in scheduler:
        raise InputError(
            f"--scheduler {scheduler}: give a Dask scheduler's address, for example "
            "tcp://10.0.0.5:8786"
        )
    return Cluster(workers=workers, scheduler=scheduler)
