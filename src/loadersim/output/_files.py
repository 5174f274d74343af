"""Writing outputs safely: checked paths, recognisable temporary names, atomic moves.

Every output loadersim writes goes first to a temporary file (or directory) beside
it, named ``.{name}.loadersim-{pid}-{random}.part{suffix}`` (:func:`temp_path`): the
process id and a random tag make it unique, the ``loadersim`` token makes it
recognisable, so a later write of the same output can remove what a killed run
left (:func:`remove_stale_files`: only files of that exact naming whose process is
no longer alive). The finished file is then moved onto the output in one atomic
step (``os.replace``; :func:`exchange` swaps two directories with Linux
``renameat2(RENAME_EXCHANGE)``).

Paths are checked before anything is written (:func:`output_target`): a symbolic
link is followed (the result goes where it points and the link stays), a dangling
link is refused, and a name too long for the temporary names beside it is refused
with one line; :func:`make_parent` creates missing parent directories and turns
the operating system's refusal into one line naming the path and the reason.

Temporary files and directories are created with mode 0666 (0777) less the umask,
so an output has the permissions an ordinary new file would have (``tempfile``'s
would be private: 0600).

Test hook: :func:`pause` lets a test stop a run at a named stage of writing (see
its docstring); it does nothing unless ``LOADERSIM_TEST_PAUSE_AT`` is set.
"""

from __future__ import annotations

import ctypes
import errno
import os
import platform
import re
import secrets
import sys
import time
from pathlib import Path

from ..errors import InputError

#: Bytes the temporary names add to an output's name: ".", ".loadersim-", a process
#: id (up to 7 digits), "-", 8 random hex digits, ".old.part" and a suffix of up to
#: 8 characters (".parquet"); the lock file ".{name}.loadersim.lock" adds fewer.
NAME_EXTRA = 48


def where(path, option: str | None) -> str:
    """How a message names an output: ``"-o PATH"``, or the path alone."""
    return f"{option} {path}" if option else str(path)


def _name_max(directory: Path) -> int:
    """The file system's longest file name [bytes] (255 where it cannot be asked)."""
    try:
        while not directory.is_dir() and directory != directory.parent:
            directory = directory.parent
        return os.pathconf(directory, "PC_NAME_MAX")
    except (OSError, ValueError):
        return 255


def output_target(path, option: str | None = None) -> Path:
    """The absolute path an output at ``path`` is written to; refuse what cannot be.

    Symbolic links (also in the parent directories) are followed: the result goes
    where ``path`` points and a link stays a link.

    Parameters
    ----------
    path : path-like
        The output as the user gave it.
    option : str, optional
        The option that gave it (``"-o"``), for the messages.

    Returns
    -------
    Path
        The resolved, absolute path.

    Raises
    ------
    InputError
        ``path`` is a dangling symbolic link (or a loop of links), or its name is too
        long to leave room for the temporary names loadersim writes beside it.
    """
    path = Path(path)
    _check_name(path, path, option)  # before any look-up, which a too long name fails
    try:
        target = Path(os.path.realpath(path))
        if path.is_symlink() and not target.exists():
            raise InputError(
                f"{where(path, option)}: a symbolic link to {os.readlink(path)}, which does "
                "not exist; create the target or give another name"
            )
    except OSError as exc:
        raise InputError(f"{where(path, option)}: {exc.strerror}") from None
    _check_name(target, path, option)
    return target


def _check_name(path: Path, shown: Path, option: str | None) -> None:
    """Refuse a name that leaves no room for the temporary names beside it."""
    size, limit = len(os.fsencode(path.name)), _name_max(path.parent) - NAME_EXTRA
    if size > limit:
        raise InputError(
            f"{where(shown, option)}: the name is {size} bytes long; give one of at most "
            f"{limit} bytes (loadersim writes temporary files named after it beside it)"
        )


def make_parent(path: Path, option: str | None = None, shown=None) -> list[Path]:
    """Create the missing parent directories of ``path``; return those it created.

    The list (deepest first) lets a run that fails remove them again; ``shown`` is
    the path as the user gave it, for the message (default ``path``).

    Raises
    ------
    InputError
        A parent cannot be created (one of them is a file, no permission, a file
        system that refuses), with the operating system's reason.
    """
    created, p = [], Path(path).parent
    try:
        while not p.exists() and p != p.parent:
            created.append(p)
            p = p.parent
        if not p.is_dir():
            raise NotADirectoryError(errno.ENOTDIR, f"{p} is not a directory")
        for d in reversed(created):
            d.mkdir()
    except OSError as exc:
        shown = path if shown is None else shown
        if exc.errno == errno.ENOTDIR:
            why = f"cannot create it: {p} is not a directory"
        else:
            why = f"cannot create the directory {path.parent}: {exc.strerror}"
        raise InputError(f"{where(shown, option)}: {why}") from None
    return created


def remove_created(dirs: list[Path]) -> None:
    """Remove the directories :func:`make_parent` created, if they are still empty."""
    for d in dirs:
        try:
            d.rmdir()
        except OSError:
            return


def temp_path(path: Path, suffix: str = "") -> Path:
    """A fresh temporary name beside ``path``: ``.{name}.loadersim-{pid}-{random}.part{suffix}``."""
    tag = f"{os.getpid()}-{secrets.token_hex(4)}"
    return path.with_name(f".{path.name}.loadersim-{tag}.part{suffix}")


def temp_pattern(path: Path, suffix: str = "") -> re.Pattern:
    """What :func:`temp_path` names for ``path`` look like; group 1 is the process id."""
    name = re.escape(path.name)
    return re.compile(rf"\.{name}\.loadersim-(\d+)-[0-9a-f]+(?:\.old)?\.part{re.escape(suffix)}")


def pid_alive(pid: int) -> bool:
    """Whether a process ``pid`` exists on this machine."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True  # it exists, but belongs to someone else
    except OverflowError:
        return False
    return True


def remove_stale_files(path: Path, suffix: str) -> None:
    """Remove temporary files of :func:`temp_path`'s naming for ``path`` left by dead runs."""
    pat = temp_pattern(path, suffix)
    try:
        entries = list(os.scandir(path.parent))
    except OSError:
        return
    for e in entries:
        m = pat.fullmatch(e.name)
        if m and e.is_file(follow_symlinks=False) and not pid_alive(int(m.group(1))):
            Path(e.path).unlink(missing_ok=True)


def open_temp(path: Path, option: str | None = None, shown=None) -> tuple[int, Path]:
    """Create a temporary file beside ``path`` (stale ones of dead runs removed first).

    Returns the open file descriptor (write-only) and the temporary path; the file has
    the permissions of an ordinary new file. ``shown``: ``path`` as the user gave it.
    """
    suffix = path.suffix
    remove_stale_files(path, suffix)
    tmp = temp_path(path, suffix)
    try:
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_CLOEXEC, 0o666)
    except OSError as exc:
        shown = path if shown is None else shown
        raise InputError(
            f"{where(shown, option)}: cannot write in {path.parent}: {exc.strerror}"
        ) from None
    return fd, tmp


def write_atomic(path, write, *, option: str | None = None) -> Path:
    """Call ``write(tmp_path)`` then move the result onto ``path``; no half file on failure.

    The temporary file (:func:`temp_path`) lies beside ``path`` (same file system, so
    the move is atomic) and is removed if ``write`` raises; whatever was at ``path``
    stays until the move. A symbolic link at ``path`` is followed (its target is
    replaced, the link stays). Returns the path written (``path`` resolved).
    """
    target = output_target(path, option)
    if target.is_dir():
        raise InputError(f"{where(path, option)}: is a directory; give a file name")
    created = make_parent(target, option)
    try:
        fd, tmp = open_temp(target, option)
        os.close(fd)
        try:
            write(tmp)
            os.replace(tmp, target)
        except BaseException:
            tmp.unlink(missing_ok=True)
            raise
    except BaseException:
        remove_created(created)
        raise
    return target


# ---------------------------------------------------------------------------
# Swapping two directories in one step
# ---------------------------------------------------------------------------

_AT_FDCWD = -100
RENAME_NOREPLACE = 1
RENAME_EXCHANGE = 2
#: renameat2's system-call number where glibc lacks the wrapper (glibc < 2.28).
_SYS_RENAMEAT2 = {"x86_64": 316, "aarch64": 276, "riscv64": 276, "i686": 353, "armv7l": 382}


def _renameat2():
    """The C function ``renameat2(olddirfd, old, newdirfd, new, flags)``, or None."""
    if not sys.platform.startswith("linux"):
        return None
    try:
        libc = ctypes.CDLL(None, use_errno=True)
    except OSError:
        return None
    f = getattr(libc, "renameat2", None)
    if f is not None:
        f.argtypes = [ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_uint]
        return f
    nr = _SYS_RENAMEAT2.get(platform.machine())
    if nr is None:
        return None

    def via_syscall(a, old, b, new, flags):
        return libc.syscall(nr, a, old, b, new, ctypes.c_uint(flags))

    return via_syscall


_RENAMEAT2 = _renameat2()


def rename2(old: Path, new: Path, flags: int) -> bool:
    """``renameat2(old, new, flags)``; False where the system or file system lacks it.

    Raises
    ------
    OSError
        Any other refusal (``new`` exists with ``RENAME_NOREPLACE``, ...).
    """
    if _RENAMEAT2 is None:
        return False
    rc = _RENAMEAT2(_AT_FDCWD, os.fsencode(old), _AT_FDCWD, os.fsencode(new), flags)
    if rc == 0:
        return True
    err = ctypes.get_errno()
    if err in (errno.EINVAL, errno.ENOSYS, errno.EOPNOTSUPP):
        return False
    raise OSError(err, os.strerror(err), str(old), None, str(new))


def exchange(a: Path, b: Path) -> bool:
    """Swap the directories (or files) ``a`` and ``b`` atomically; False if unsupported."""
    return rename2(a, b, RENAME_EXCHANGE)


# ---------------------------------------------------------------------------
# Test hook
# ---------------------------------------------------------------------------


def pause(stage: str) -> None:
    """Test hook: stop at ``stage`` of writing an output while a test looks (or kills).

    Only when the environment variable ``LOADERSIM_TEST_PAUSE_AT`` equals ``stage``:
    print ``loadersim-test: paused at STAGE pid PID`` to standard error, then wait
    until the file named by ``LOADERSIM_TEST_PAUSE_FILE`` disappears (polled every
    10 ms, at most 60 s) and go on. The stages of an output directory are
    ``part-created``, ``files-written`` (just before the swap), ``swapped`` (before
    the old version is removed) and ``removing`` (midway through removing it).
    """
    if os.environ.get("LOADERSIM_TEST_PAUSE_AT") != stage:
        return
    print(f"loadersim-test: paused at {stage} pid {os.getpid()}", file=sys.stderr, flush=True)
    flag = os.environ.get("LOADERSIM_TEST_PAUSE_FILE", "")
    deadline = time.monotonic() + 60.0
    while flag and os.path.lexists(flag) and time.monotonic() < deadline:
        time.sleep(0.01)
