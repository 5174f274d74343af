"""Outputs: what loadersim writes and replaces.

The policy every command follows:

- loadersim replaces only what it can tell it wrote. A result directory (``plan``,
  ``sweep``, ``simulate``, ``demo``) holds a mark file, :data:`MARK`
  (``.loadersim-output``), listing every name loadersim wrote into it. A rerun
  replaces such a directory only while it holds nothing but those names; any other
  entry (a file or folder of the user's) makes the run refuse, before any computing,
  with one line naming the first such entry. An existing directory without the mark
  is refused; an empty one is fine.
- A run whose output directory is, or holds, one of its inputs (the log, the plan,
  the design file; paths resolved, through symbolic links) is refused.
- A single-file output (``generate``'s log, the PNGs of ``inspect``, ``workspace``,
  ``statics``, the HTML of ``report``) carries no mark: an existing file is replaced
  only with ``--force``, never when it is one of the command's inputs, never when it
  is not a regular file. It is written to a temporary file beside it and moved into
  place in one step.
- A symbolic link given as the output is followed: the result goes where it points
  and the link stays. A dangling link is refused.
- A bad output path (a parent that is a file, a name too long, a place that cannot
  be created, no permission) is one line naming the option, the path and the
  operating system's reason; exit status 2.
- Replacing is atomic and recoverable. The new result is built in a sibling
  ``.{name}.loadersim-{pid}-{random}.part`` directory that holds the mark (first as
  a part, then listing the files), then swapped with the output in one step (Linux
  ``renameat2(RENAME_EXCHANGE)``); the old version then lies in the part's place
  and is removed, its mark last. Where the exchange is not supported, two renames
  under the lock (the old version to ``.{name}.loadersim-{pid}-{random}.old.part``
  first), and a run that finds the output missing with such a complete old version
  beside it restores it. Nothing else is touched: ``.OUT.old`` and any other name
  the user may own stay.
- One writer at a time: a run holds an exclusive lock (``flock``) on
  ``.{name}.loadersim.lock`` beside the output from before its checks until after
  its clean-up; a second run on the same output refuses at once with one line
  ("another loadersim run (pid N) is writing OUT"). The lock file is removed at
  the end.
- Leftovers: holding the lock, a run first removes what earlier runs on the same
  output left (siblings named ``.{name}.loadersim-*.part`` that carry the mark;
  those of earlier versions, ``.{name}.XXXXXXXX.part`` with their one-line mark,
  too), so after any kill the next run finds (or restores) the last complete output
  and leaves no leftover. Temporary files of single-file outputs are removed by the
  next write of the same output once their process is gone.

Test hook: ``LOADERSIM_TEST_PAUSE_AT=STAGE`` and ``LOADERSIM_TEST_PAUSE_FILE=PATH``
stop a run at a stage of writing a directory (``part-created``, ``files-written``,
``swapped``, ``removing``) until PATH disappears (:func:`loadersim.output._files.pause`);
the kill-and-race tests (tests/output/test_output_safety.py) use it.
"""

from __future__ import annotations

import json
import os
import re
from collections.abc import Iterable, Iterator
from contextlib import contextmanager
from pathlib import Path

from ..errors import InputError
from ..output._files import (
    RENAME_NOREPLACE,
    exchange,
    make_parent,
    open_temp,
    output_target,
    pause,
    remove_created,
    rename2,
    temp_path,
    temp_pattern,
    where,
    write_atomic,
)
from ._lock import locked

MARK = ".loadersim-output"
#: The first field of a mark: a complete output, or a directory still being built.
DONE, PART = "loadersim-output", "loadersim-part"
#: The stages :func:`loadersim.output._files.pause` can stop at while a directory is written.
STAGES = ("part-created", "files-written", "swapped", "removing")
#: The one-line mark of loadersim versions that did not list their files.
_LEGACY = "legacy"


# ------------------------------------------------------------------ the mark


def read_mark(d: Path) -> dict | None:
    """The mark of directory ``d`` (keys ``loadersim``, ``command``, ``files``), or None.

    A mark of the one-line format of earlier versions reads as ``loadersim`` =
    ``"legacy"`` with no files; anything else at :data:`MARK` is no mark.
    """
    try:
        text = (Path(d) / MARK).read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError):
        return None
    try:
        m = json.loads(text)
    except ValueError:
        legacy = text.startswith("written by `loadersim ")
        return {"loadersim": _LEGACY, "files": []} if legacy else None
    if not isinstance(m, dict) or m.get("loadersim") not in (DONE, PART):
        return None
    files = m.get("files")
    if not (isinstance(files, list) and all(_inside(f) for f in files)):
        return None  # (a list naming "../x" or "/x" is no mark of ours)
    return m


def _inside(name) -> bool:
    """Whether ``name`` is a relative POSIX path that stays inside its directory."""
    if not isinstance(name, str) or not name or name.startswith("/"):
        return False
    return all(part not in ("", ".", "..") for part in name.split("/"))


def _write_mark(d: Path, what: str, state: str, files: Iterable[str] = ()) -> None:
    mark = {
        "loadersim": state,
        "command": what,
        "note": f"written by `loadersim {what}`; loadersim replaces this directory only "
        "while it holds nothing but the files listed here",
        "files": sorted(files),
    }
    text = json.dumps(mark, indent=1) + "\n"
    write_atomic(d / MARK, lambda p: p.write_text(text, encoding="utf-8"))


def entries(d: Path) -> list[str]:
    """Every entry below ``d`` but its mark, as relative POSIX paths, parents first.

    Symbolic links are entries, never followed.
    """

    def fail(exc: OSError):
        raise InputError(f"{d}: cannot read {exc.filename}: {exc.strerror}")

    out = []
    for root, dirs, files in os.walk(d, onerror=fail):
        dirs.sort()
        rel = Path(root).relative_to(d)
        out += [(rel / n).as_posix() for n in sorted(dirs + files)]
    return [e for e in out if e != MARK]


# ------------------------------------------------------------------ checks


def _check_inputs(target: Path, shown: Path, option: str, inputs) -> None:
    """Refuse an output directory that is or holds one of ``inputs``."""
    for inp in inputs:
        if inp is None:
            continue
        r = Path(os.path.realpath(inp))
        if r == target or target in r.parents:
            raise InputError(
                f"{option} {shown}: holds the input {inp}, which the run would replace; "
                f"give another {option}"
            )


def _check_existing(out: Path, shown: Path, option: str) -> None:
    """Refuse ``out`` unless it is absent, empty, or a loadersim output and nothing else."""
    if not os.path.lexists(out):
        return
    if not out.is_dir():
        raise InputError(f"{option} {shown}: exists and is not a directory; give another name")
    mark = read_mark(out)
    if mark is None:
        with os.scandir(out) as it:  # no walk of a directory that is not ours
            empty = next(it, None) is None
        if not empty:
            raise InputError(
                f"{option} {shown}: the directory exists and was not written by loadersim "
                f"(no {MARK} file); give a new or empty directory"
            )
        return
    if mark["loadersim"] != DONE:
        raise InputError(
            f"{option} {shown}: its {MARK} does not list what loadersim wrote (an earlier "
            "version wrote it, or a run was cut short), so loadersim cannot tell its files "
            f"from yours; move it away or give another {option}"
        )
    listed = set(mark["files"])
    foreign = next((e for e in entries(out) if e not in listed), None)
    if foreign is not None:
        raise InputError(
            f"{option} {shown}: {shown / foreign} was not written by loadersim (its {MARK} "
            f"does not list it); move it out of {shown} or give another {option}"
        )


# ------------------------------------------------------------------ leftovers


def _leftovers(out: Path) -> list[Path]:
    """Marked directories earlier runs on ``out`` left beside it (nothing else)."""
    ours = temp_pattern(out)
    legacy = re.compile(rf"\.{re.escape(out.name)}\.[a-z0-9_]{{8}}\.part")
    found = []
    for e in os.scandir(out.parent):
        is_ours, is_legacy = ours.fullmatch(e.name), legacy.fullmatch(e.name)
        if not (is_ours or is_legacy) or not e.is_dir(follow_symlinks=False):
            continue
        mark = read_mark(Path(e.path))
        state = None if mark is None else mark["loadersim"]
        if (is_ours and state in (DONE, PART)) or (is_legacy and state == _LEGACY):
            found.append(Path(e.path))
    return sorted(found)


def remove_output(d: Path, *, hook: bool = False) -> None:
    """Remove a marked directory loadersim wrote, its mark last.

    A complete output loses only the names its mark lists, a part everything. If a
    name cannot be removed, the mark and the directory stay (the next run tries
    again); if an entry that is not listed stays, the directory stays with it
    (nothing of the user's goes). ``hook``: the test stage ``removing`` after the
    first entry.
    """
    mark = read_mark(d)
    names = mark["files"] if mark is not None and mark["loadersim"] == DONE else entries(d)
    ok = True
    for i, rel in enumerate(sorted(names, key=lambda r: r.count("/"), reverse=True)):
        p = d / rel
        try:
            if p.is_dir() and not p.is_symlink():
                p.rmdir()
            else:
                p.unlink(missing_ok=True)
        except OSError:
            ok = False
        if hook and i == 0:
            pause("removing")
    if hook and not names:
        pause("removing")
    if ok:
        (d / MARK).unlink(missing_ok=True)
        try:
            d.rmdir()
        except OSError:
            pass


def _recover_and_clean(out: Path) -> None:
    """Restore a complete old version if ``out`` is missing; remove the other leftovers."""
    left = _leftovers(out)
    if not os.path.lexists(out):
        olds = [
            p for p in left if p.name.endswith(".old.part") and read_mark(p)["loadersim"] == DONE
        ]
        if olds:
            best = max(olds, key=lambda p: (p / MARK).stat().st_mtime)
            os.rename(best, out)
            left.remove(best)
    for p in left:
        remove_output(p)


# ------------------------------------------------------------------ the swap


def _old_path(part: Path) -> Path:
    """Where the two-rename fallback moves the old version: ``... .old.part`` beside it."""
    return part.with_name(part.name.removesuffix(".part") + ".old.part")


def _put_in_place(part: Path, out: Path, shown: Path, option: str) -> Path | None:
    """Move the finished ``part`` onto ``out``; return where the old version now lies."""
    if os.path.lexists(out) and read_mark(out) is None:
        try:
            out.rmdir()  # an empty directory of the user's (checked under the lock)
        except OSError:
            raise InputError(
                f"{option} {shown}: the directory changed while the run wrote; give another "
                f"{option}"
            ) from None
    if not os.path.lexists(out):
        if not rename2(part, out, RENAME_NOREPLACE):
            os.rename(part, out)
        return None
    if exchange(part, out):
        return part
    old = _old_path(part)
    os.rename(out, old)
    os.rename(part, out)
    return old


def _undo(part: Path, out: Path) -> None:
    """After a failure: put a moved-away old version back, remove the part."""
    old = _old_path(part)
    if not os.path.lexists(out) and os.path.isdir(old):
        os.rename(old, out)
    for d in (part, old):
        if os.path.isdir(d) and read_mark(d) is not None:
            remove_output(d)


@contextmanager
def output_dir(
    out: Path, what: str, option: str = "-o", *, inputs: Iterable = ()
) -> Iterator[Path]:
    """Write a result directory safely: yield a temporary directory, then put it in place.

    The checks, the lock, the clean-up of earlier runs' leftovers and the swap are
    those of the module's policy; everything is checked before the ``with`` body runs.

    Parameters
    ----------
    out : path-like
        The output directory as the user gave it (a symbolic link is followed).
    what : str
        The command, written into the mark (``"plan"``).
    option : str
        The option that gave ``out``, for the messages.
    inputs : iterable of path-like, optional
        The run's input files; ``out`` must not be or hold any of them.

    Yields
    ------
    Path
        The directory to write the results into; on success it replaces ``out``, on
        failure (any exception, also a signal turned into one) it is removed.
    """
    shown = Path(out)
    target = output_target(shown, option)
    if target == target.parent:
        raise InputError(f"{option} {shown}: give a directory below {target}")
    _check_inputs(target, shown, option, inputs)
    created = make_parent(target, option, shown)
    try:
        with locked(target, shown, option):
            _recover_and_clean(target)
            _check_existing(target, shown, option)
            part = temp_path(target)
            try:
                _make_part(part, what, shown, option)
                pause("part-created")
                yield part
                _write_mark(part, what, DONE, entries(part))
                pause("files-written")
                old = _put_in_place(part, target, shown, option)
                pause("swapped")
                if old is None:
                    pause("removing")
                else:
                    remove_output(old, hook=True)
            except BaseException:
                _undo(part, target)
                raise
    except BaseException:
        remove_created(created)
        raise


def _make_part(part: Path, what: str, shown: Path, option: str) -> None:
    try:
        os.mkdir(part, 0o777)
    except OSError as exc:
        raise InputError(
            f"{option} {shown}: cannot write in {part.parent}: {exc.strerror}"
        ) from None
    _write_mark(part, what, PART)


# ------------------------------------------------------------------ single files


def output_file(path: Path, *, force: bool, inputs: Iterable = (), option: str = "-o") -> Path:
    """Check a single-file output; return the path to write it to (links followed).

    Parameters
    ----------
    path : path-like
        The output as the user gave it.
    force : bool
        Replace an existing file (``--force``).
    inputs : iterable of path-like, optional
        The command's inputs: the output may not be one of them, even with ``force``.
    option : str
        The option that gave ``path``, for the messages.

    Missing parent directories are created, and a temporary file is written and
    removed beside the output, so that a place that cannot be written is refused
    before the work.

    Raises
    ------
    InputError
        The path cannot be written (see :func:`loadersim.output._files.output_target`), is
        an input, a directory or not a regular file, or exists and ``force`` is False.
    """
    shown = Path(path)
    target = output_target(shown, option)
    for inp in inputs:
        if inp is not None and Path(os.path.realpath(inp)) == target:
            raise InputError(
                f"{where(shown, option)}: is the input {inp}; give another name (--force does "
                "not replace an input)"
            )
    if target.is_dir():
        raise InputError(f"{where(shown, option)}: is a directory; give a file name")
    if os.path.lexists(target) and not target.is_file():
        raise InputError(f"{where(shown, option)}: exists and is not a regular file")
    if os.path.lexists(target) and not force:
        raise InputError(
            f"{where(shown, option)}: the file exists; give another name or --force to replace it"
        )
    created = make_parent(target, option, shown)  # and try writing beside it, before the work
    try:
        fd, tmp = open_temp(target, option, shown)
    except InputError:
        remove_created(created)
        raise
    os.close(fd)
    tmp.unlink()
    return target
