"""Output files of the tools: written whole or not at all, and never over anything but a file.

The rule is the SIL's (host_sim/outfile.h): a regular file, or one that is not there yet, is
written to a temporary name in its folder and renamed over the target when complete, so a reader
never sees half a file and a failed run leaves the old one; a device or FIFO, or a symlink to one,
is written in place (never replaced); a symlink to a regular file is followed and its target
replaced, so the link stays; anything under /dev or /proc (/dev/fd/1 redirected to a file) is
written in place; "-" and /dev/stdout (/dev/fd/1) are standard output. The temporaries in use are registered:
cleanup_on_signal() makes SIGINT, SIGTERM and SIGHUP remove them before the program dies of the
signal.
"""

from __future__ import annotations

import os
import shutil
import signal
import stat
import sys
import tempfile
from contextlib import contextmanager
from pathlib import Path

ATOMIC, IN_PLACE, STDOUT = "atomic", "in place", "stdout"

_registered: set[str] = set()
_handled: set[int] = set()


def _umask() -> int:
    umask = os.umask(0o022)
    os.umask(umask)
    return umask


def _on_signal(sig, _frame) -> None:
    for tmp in list(_registered):
        try:
            os.unlink(tmp)
        except OSError:
            pass
    _registered.clear()
    signal.signal(sig, signal.SIG_DFL)
    os.kill(os.getpid(), sig)


def cleanup_on_signal(signals=(signal.SIGINT, signal.SIGTERM, signal.SIGHUP)) -> None:
    """Remove the registered temporaries on these signals, then die of the signal (exit status
    128 + N, as a program without a handler). A signal the parent ignores stays ignored. Only from
    the main thread (Python's rule); called by the tools at start-up (a tool for which a signal is
    a normal end, as Ctrl-C for the monitor, leaves that one out and commits)."""
    for sig in signals:
        if sig in _handled:
            continue
        try:
            if signal.getsignal(sig) == signal.SIG_IGN:
                continue
            signal.signal(sig, _on_signal)
        except ValueError:          # not the main thread: the caller's own handling applies
            return
        _handled.add(sig)


def is_stdout(path) -> bool:
    return str(path) in ("-", "/dev/stdout", "/dev/fd/1", "/proc/self/fd/1")


def _system_path(p: str) -> bool:
    """/dev and /proc: devices and the kernel's magic links (/dev/fd/N), never renamed over."""
    return p.startswith(("/dev/", "/proc/"))


def classify(path) -> tuple[str, str]:
    """(ATOMIC | IN_PLACE | STDOUT, the file to write): a symlink to a regular file resolved.
    OSError for a folder or a socket."""
    p = str(path)
    if is_stdout(p):
        return STDOUT, p
    try:
        ls = os.lstat(p)
    except FileNotFoundError:
        return ATOMIC, p
    st = ls
    if _system_path(p) and not stat.S_ISDIR(ls.st_mode):
        return IN_PLACE, p
    if stat.S_ISLNK(ls.st_mode):
        try:
            st = os.stat(p)
        except FileNotFoundError:
            return IN_PLACE, p          # dangling: written through the link, creating its target
        if stat.S_ISREG(st.st_mode):
            return ATOMIC, os.path.realpath(p)
    if stat.S_ISDIR(st.st_mode):
        raise IsADirectoryError(f"{p}: is a directory")
    if stat.S_ISSOCK(st.st_mode):
        raise OSError(f"{p}: is a socket")
    return (ATOMIC if stat.S_ISREG(st.st_mode) else IN_PLACE), p


def _new_tmp(target: str, suffix: str, in_tmpdir: bool) -> str:
    folder = None if in_tmpdir else (os.path.dirname(os.path.abspath(target)) or ".")
    fd, tmp = tempfile.mkstemp(prefix=f".{os.path.basename(target)}.", suffix=suffix, dir=folder)
    _registered.add(tmp)
    os.close(fd)
    return tmp


def _discard(tmp: str) -> None:
    try:
        os.unlink(tmp)
    except FileNotFoundError:
        pass
    _registered.discard(tmp)


def _copy_into(tmp: str, kind: str, target: str) -> None:
    """A finished temporary into an in-place target or stdout."""
    with open(tmp, "rb") as src:
        if kind == STDOUT:
            sys.stdout.flush()
            shutil.copyfileobj(src, sys.stdout.buffer)
            sys.stdout.buffer.flush()
        else:
            with open(target, "wb") as dst:   # a device or FIFO is not truncated by this
                shutil.copyfileobj(src, dst)


class OutputSet:
    """Files written to temporaries and put in place together by commit() (abort() drops them).
    tmp_for(final) gives a path to write (for writers that want a path, e.g. matplotlib, asammdf);
    open_text(final) an open text file. A file target's temporary is in its folder and renamed;
    a device, FIFO or stdout target's is in $TMPDIR and copied into the target at commit."""

    def __init__(self):
        self.files: list[tuple[str, str, str, object, int | None]] = []  # (kind, target, tmp, handle, mode)

    def tmp_for(self, final, suffix: str = ".tmp", mode: int | None = None) -> str:
        kind, target = classify(final)
        tmp = _new_tmp(target, suffix, in_tmpdir=kind != ATOMIC)
        if kind == ATOMIC:
            keep = None
            try:
                keep = stat.S_IMODE(os.stat(target).st_mode)
            except FileNotFoundError:
                pass
            os.chmod(tmp, mode if mode is not None else (keep if keep is not None else 0o666 & ~_umask()))
        self.files.append((kind, target, tmp, None, mode))
        return tmp

    def open_text(self, final, newline: str | None = "\n"):
        tmp = self.tmp_for(final)
        fh = open(tmp, "w", encoding="utf-8", newline=newline)
        kind, target, _, _, mode = self.files[-1]
        self.files[-1] = (kind, target, tmp, fh, mode)
        return fh

    def commit(self) -> list[str]:
        for _, _, _, fh, _ in self.files:
            if fh is not None:
                fh.flush()
                os.fsync(fh.fileno())
                fh.close()
        done = []
        try:
            for kind, target, tmp, _, _ in self.files:
                if kind == ATOMIC:
                    os.replace(tmp, target)
                    _registered.discard(tmp)
                else:
                    _copy_into(tmp, kind, target)
                    _discard(tmp)
                done.append(target)
        finally:
            for _, _, tmp, _, _ in self.files:
                if tmp in _registered:
                    _discard(tmp)
            self.files = []
        return done

    def abort(self) -> None:
        for _, _, tmp, fh, _ in self.files:
            if fh is not None:
                fh.close()
            _discard(tmp)
        self.files = []


@contextmanager
def output_file(path, binary: bool = False, mode: int | None = None):
    """An open file for path under the rules above, put in place when the block ends normally,
    dropped when it raises."""
    out = OutputSet()
    try:
        tmp = out.tmp_for(path, mode=mode)
        fh = open(tmp, "wb" if binary else "w", **({} if binary else {"encoding": "utf-8", "newline": "\n"}))
        kind, target, _, _, m = out.files[-1]
        out.files[-1] = (kind, target, tmp, fh, m)
        yield fh
        out.commit()
    except BaseException:
        out.abort()
        raise


def write_atomic(path: Path, text: str, mode: int | None = None) -> None:
    """Write text (UTF-8, LF) to path: through a temporary file in the same folder and a rename
    for a file, so a reader never sees half a file and a failed run leaves the old file in place;
    in place for a device, FIFO or symlink to one; "-" is stdout. A new file gets the mode a plain
    open() would give it (0666 less the umask), a replaced one keeps its own, or exactly mode when
    given (0o600 for a secret: it is set before the text is written)."""
    with output_file(path, mode=mode) as fh:
        fh.write(text)


def replace_block(doc: Path, begin: str, end: str, text: str) -> bool:
    """Replace what lies between the marker lines begin and end of doc with
    text (atomically). A marker counts only as a line of its own, so prose
    that names the markers is left alone. Returns False, leaving doc alone,
    when a marker line is missing."""
    body = Path(doc).read_text(encoding="utf-8")
    lines = body.split("\n")
    try:
        b = lines.index(begin)
        e = lines.index(end, b + 1)
    except ValueError:
        return False
    head = "\n".join(lines[:b + 1])
    tail = "\n".join(lines[e:])
    write_atomic(doc, f"{head}\n{text}{tail}")
    return True
