"""``loadersim send LOG --to udp:HOST:PORT``: stream a log as input datagrams (docs/live.md).

The log is read with the options of ``plan`` (:mod:`loadersim.cli._log`) and sent in
real time (``--speed`` times), one version-1 datagram per sample
(:func:`loadersim.live.sender.send_log`). Nothing is written.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from ..errors import InputError
from ._app import app
from ._log import (
    AccelUnitOption,
    ColumnOption,
    OmegaUnitOption,
    ResampleOption,
    TimeUnitOption,
    print_notes,
    read,
)
from ._types import positive

KeyFileOption = Annotated[
    Path | None,
    typer.Option(
        "--key-file",
        help="Shared key for HMAC-SHA256 authentication: the file's bytes, stripped of "
        "surrounding white space (the receiver is given the same file).",
        dir_okay=False,
    ),
]
AllowRemoteOption = Annotated[
    bool,
    typer.Option(
        "--allow-remote",
        help="Allow an address beyond this machine (default: loopback only; give a "
        "--key-file with it).",
    ),
]


def read_key_file(path: Path | None, option: str = "--key-file") -> bytes | None:
    """The shared key: the file's bytes, stripped; None without a file.

    An unreadable or empty file is one line naming ``option`` and the path as typed.
    """
    if path is None:
        return None
    try:
        key = Path(path).read_bytes().strip()
    except OSError as exc:
        raise InputError(f"{option} {path}: cannot read it ({exc.strerror or exc})") from None
    if not key:
        raise InputError(f"{option} {path}: the file is empty; put the shared key in it")
    return key


@app.command("send", short_help="Stream a log as live input datagrams over UDP.")
def send_command(
    log: Annotated[
        Path, typer.Argument(help="Cab-motion log (.csv or .parquet; see `loadersim inspect`).")
    ],
    to: Annotated[
        str,
        typer.Option(
            "--to", help="Where to send: udp:HOST:PORT (loopback only without --allow-remote)."
        ),
    ],
    speed: Annotated[
        float,
        typer.Option(
            "--speed", click_type=positive("x real time"), help="Times real time (2: twice)."
        ),
    ] = 1.0,
    key_file: KeyFileOption = None,
    as_json: Annotated[
        bool, typer.Option("--json", help="Send the JSON form of the datagrams (not binary).")
    ] = False,
    stop_at_end: Annotated[
        bool,
        typer.Option("--stop-at-end", help="End with a datagram with the STOP flag (fade)."),
    ] = False,
    allow_remote: AllowRemoteOption = False,
    column: ColumnOption = None,
    time_unit: TimeUnitOption = "s",
    omega_unit: OmegaUnitOption = "rad/s",
    accel_unit: AccelUnitOption = "m/s2",
    resample: ResampleOption = False,
):
    """Send a cab-motion LOG as version-1 input datagrams in real time (docs/live.md)."""
    from ..live.addresses import check_loopback, parse_udp
    from ..live.sender import LATE_S, send_log

    where = f"--to {to}"
    if not to.startswith("udp:"):
        raise InputError(f"{where}: give udp:HOST:PORT, e.g. udp:127.0.0.1:9000")
    host, port = parse_udp(to, where, port_zero=False)
    check_loopback(host, where, allow_remote, "sends")
    key = read_key_file(key_file)
    lg = read(log, column, time_unit, omega_unit, accel_unit, resample)
    print_notes(lg.notes)
    r = send_log(lg, host, port, speed=speed, key=key, json=as_json, stop_flag_at_end=stop_at_end)
    print(
        f"sent {r['sent']} datagrams to {to} in {r['duration_s']:.2f} s (speed {speed:g}); "
        f"{r['late']} late (more than {LATE_S * 1e3:g} ms after their time, the worst "
        f"{r['max_late_s'] * 1e3:.2f} ms)"
    )
