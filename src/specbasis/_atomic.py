"""Atomic file output: write to a temporary file beside the target, then rename.

An interrupted run therefore leaves either the old file or the new one, never
half a file.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from pathlib import Path


def _naming(exc: OSError, path: Path) -> OSError:
    """``exc`` about ``path``, the file the caller asked for, not the temporary one."""
    return type(exc)(exc.errno, exc.strerror, str(path))


@contextlib.contextmanager
def atomic_path(path, suffix: str | None = None):
    """Yield a temporary path in ``path``'s folder; rename it over ``path`` on success.

    ``suffix`` (default: that of ``path``) lets writers that infer the format
    from the extension (matplotlib, numpy) see the right one.
    """
    path = Path(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(
            prefix=f".{path.name}.", suffix=path.suffix if suffix is None else suffix,
            dir=path.parent,
        )
    except OSError as exc:
        if exc.errno is None:
            raise
        raise _naming(exc, path) from exc
    try:
        os.close(fd)
        # mkstemp creates 0600; give the file the permissions a plain open() would.
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        yield Path(tmp)
        os.replace(tmp, path)
    except OSError as exc:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        # Only errors about the temporary file are renamed; others name their own file.
        if exc.errno is None or exc.filename is None or Path(exc.filename) != Path(tmp):
            raise
        raise _naming(exc, path) from exc
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def write_text(path, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically and return the path."""
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return Path(path)
