"""Sources of cab motion for the live loop: UDP datagrams, a replayed log, plug-ins.

Every source has the methods of :class:`Source` (subclass it, or duck-type them):
``open``, ``start``, ``poll`` (the newest accepted sample since the last poll, never
blocking), ``wait``, ``finished``, ``counters`` and ``close``. :func:`open_source`
makes one from the ``--source`` text. :class:`~loadersim.live.hold.InputHold`
(re-exported here) turns a slower source's samples into a demand every cycle.
The sources live in :mod:`.source_base`, :mod:`.udp_source` and :mod:`.replay_source`;
their names are importable from here. See docs/live.md, "Sources".
"""

from __future__ import annotations

import importlib

from ..errors import InputError
from .addresses import check_loopback, parse_udp
from .hold import InputHold
from .replay_source import MAX_REPLAY_LAG_S, ReplaySource
from .source_base import Source, carried_flags, new_counters
from .udp_source import MAX_SESSIONS, UdpSource

__all__ = [
    "ENTRY_POINT_GROUP",
    "MAX_REPLAY_LAG_S",
    "MAX_SESSIONS",
    "InputHold",
    "ReplaySource",
    "Source",
    "UdpSource",
    "carried_flags",
    "check_loopback",
    "new_counters",
    "open_source",
    "parse_udp",
]

#: The entry-point group in which installed packages name their sources.
ENTRY_POINT_GROUP = "loadersim.live_sources"


def _plugin(spec: str, where: str):
    """The factory a plug-in spec names: an entry point of the group, or module:attr."""
    from importlib.metadata import entry_points

    found = [ep for ep in entry_points(group=ENTRY_POINT_GROUP) if ep.name == spec]
    if found:
        return found[0].load()
    mod, sep, attr = spec.partition(":")
    names = sorted(ep.name for ep in entry_points(group=ENTRY_POINT_GROUP))
    if not sep or not mod or not attr:
        raise InputError(
            f"{where}: unknown source; give udp:ADDR:PORT, replay:LOG, module:attr (a class "
            f"or factory) or an installed plug-in's name ({', '.join(names) or 'none installed'}"
            f"; entry point group {ENTRY_POINT_GROUP})"
        )
    try:
        factory = importlib.import_module(mod)
        for part in attr.split("."):
            factory = getattr(factory, part)
    except ImportError as exc:
        raise InputError(f"{where}: cannot import module {mod!r} ({exc})") from None
    except AttributeError:
        raise InputError(f"{where}: module {mod!r} has no {attr!r}") from None
    return factory


def open_source(
    spec: str,
    *,
    key: bytes | None = None,
    speed: float = 1.0,
    clock: str = "real",
    read_options: dict | None = None,
    allow_remote: bool = False,
    option: str = "--source",
    **options,
) -> Source:
    """The source that ``spec`` names (not opened yet: call ``open()``).

    Parameters
    ----------
    spec : str
        ``udp:ADDR:PORT`` (:class:`UdpSource`), ``replay:PATH`` (:class:`ReplaySource`
        of :func:`~loadersim.motion.cablog.read_log` of PATH), the name of an entry
        point of the group :data:`ENTRY_POINT_GROUP`, or ``module:attr``; the last two
        name a class or factory called with ``**options``.
    key : bytes, optional
        Shared key of a UDP source; a plug-in gets it as its ``key`` option.
    speed : float
        Replay speed (log seconds per second).
    clock : {"real", "simulated"}
        A replay's clock; a UDP source on the simulated clock gives every datagram in
        turn (``fifo``).
    read_options : dict, optional
        Keywords of ``read_log`` for a replay (the command's log-reading options).
    allow_remote : bool
        Let a UDP source listen beyond the loopback address; a plug-in gets
        ``allow_remote=True`` when it is set.
    option : str
        The option the spec came from, for messages (``--source udp:...: ...``).
    **options
        Keywords of a plug-in's factory.

    Raises
    ------
    InputError
        An unknown spec, a bad port or host, a plug-in that cannot be found or
        is not a source (one line naming the spec as typed).
    """
    where = f"{option} {spec}"
    if spec.startswith("udp:"):
        host, port = parse_udp(spec, where)
        fifo = clock == "simulated"
        return UdpSource(host, port, key, allow_remote=allow_remote, where=where, fifo=fifo)
    if spec.startswith("replay:"):
        from ..motion.cablog import read_log

        path = spec[len("replay:") :]
        if not path:
            raise InputError(f"{where}: give replay:LOG, the path of a log")
        return ReplaySource(read_log(path, **(read_options or {})), speed, clock=clock)
    if key is not None:  # a plug-in's own datagrams (the loader's controls) take the key
        options["key"] = key
    if allow_remote:
        options["allow_remote"] = True
    try:
        source = _plugin(spec, where)(**options)
    except TypeError as exc:  # options it does not take
        raise InputError(f"{where}: the plug-in refused {', '.join(options)} ({exc})") from None
    if not callable(getattr(source, "poll", None)):
        raise InputError(f"{where}: the plug-in gave {type(source).__name__}, not a source")
    return source
