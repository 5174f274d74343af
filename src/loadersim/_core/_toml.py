"""TOML input files read in one way: every failure one line naming the file as given."""

from __future__ import annotations

import tomllib
from pathlib import Path

from ..errors import InputError

__all__ = ["read_toml"]


def read_toml(path, what: str, *, missing: str = "") -> dict:
    """The dictionary of the TOML file ``path``.

    Parameters
    ----------
    path : path-like
        As the user gave it (the messages start with it).
    what : str
        What the file should be, for the messages ("a TOML specification").
    missing : str, optional
        The whole message when there is no such file; default
        ``"{path}: no such file; give {what}"``.

    Raises
    ------
    InputError
        No such file, unreadable, not UTF-8, not valid TOML.
    """
    where = str(path)
    try:
        raw = Path(path).read_bytes()
    except FileNotFoundError:
        raise InputError(missing or f"{where}: no such file; give {what}") from None
    except OSError as e:
        raise InputError(f"{where}: cannot be read ({e.strerror or e}); give a TOML file") from None
    try:
        return tomllib.loads(raw.decode("utf-8"))
    except UnicodeDecodeError:
        raise InputError(f"{where}: not UTF-8 text; give {what}") from None
    except tomllib.TOMLDecodeError as e:
        raise InputError(f"{where}: not valid TOML ({e})") from None
