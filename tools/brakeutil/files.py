"""Output files of the tools: written whole or not at all."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path


def write_atomic(path: Path, text: str, mode: int | None = None) -> None:
    """Write text (UTF-8, LF) to path through a temporary file in the same
    folder and a rename, so a reader never sees half a file and a failed
    run leaves the old file in place. The file gets the mode a plain open()
    would give it (0666 less the umask), or exactly mode when given (0o600
    for a secret: it is set before the text is written)."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    umask = os.umask(0o022)
    os.umask(umask)
    try:
        os.chmod(tmp, (0o666 & ~umask) if mode is None else mode)  # mkstemp's 0600 is for the temporary name only
        with os.fdopen(fd, "w", encoding="utf-8", newline="\n") as fh:
            fh.write(text)
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise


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
