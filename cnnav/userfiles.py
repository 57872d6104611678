"""Reading the files a user names (configs, arenas, sweep files, model and state files, MCAP
logs): only regular files, of a bounded size, every problem one located line.

A device (``/dev/zero``), a FIFO or a socket is refused as "not a file" before a byte is read:
the file is opened without blocking (a FIFO with no writer would wait forever) and its type
taken from the open descriptor, so what is checked is what is read.
"""

from __future__ import annotations

import json
import os
import stat
from pathlib import Path
from typing import Any, BinaryIO

from cnnav.errors import ConfigError, located

#: the largest text file (YAML) a user may hand cnnav: a config is ~5 KB, an arena with
#: hundreds of walls ~100 KB
MAX_TEXT_BYTES = 4 << 20
#: the largest JSON file (a model: at most 65,536 patterns; a state's sigma window)
MAX_JSON_BYTES = 64 << 20


def kind_of(mode: int) -> str:
    """What a file of ``mode`` is, for messages: ``a directory``, ``a FIFO``, ..."""
    if stat.S_ISDIR(mode):
        return "a directory"
    if stat.S_ISFIFO(mode):
        return "a FIFO"
    if stat.S_ISCHR(mode) or stat.S_ISBLK(mode):
        return "a device"
    if stat.S_ISSOCK(mode):
        return "a socket"
    return "a file" if stat.S_ISREG(mode) else "not a regular file"


def open_regular(path: str | Path, missing: str = "file not found") -> BinaryIO:
    """``path`` opened for reading in binary, if it is a regular file (symlinks followed);
    else ConfigError ``PATH: missing`` (``missing``), ``PATH: not a file (a FIFO)``, ...
    or ``PATH: cannot read: REASON``."""
    p = Path(path)
    flags = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_NOCTTY", 0)
    try:
        fd = os.open(p, flags | getattr(os, "O_CLOEXEC", 0))
    except FileNotFoundError:
        raise ConfigError(located(p, None, missing)) from None
    except OSError as exc:
        raise ConfigError(located(p, None, f"cannot read: {exc.strerror or exc}")) from None
    mode = os.fstat(fd).st_mode
    if not stat.S_ISREG(mode):
        os.close(fd)
        raise ConfigError(located(p, None, f"not a file ({kind_of(mode)})"))
    if flags & getattr(os, "O_NONBLOCK", 0):  # reads of a regular file never block anyway
        os.set_blocking(fd, True)
    return os.fdopen(fd, "rb")


def read_bytes(path: str | Path, max_bytes: int = MAX_JSON_BYTES,
               missing: str = "file not found") -> bytes:
    """The bytes of the regular file ``path`` (:func:`open_regular`), at most ``max_bytes``
    of them (a larger file is a ConfigError naming the limit)."""
    with open_regular(path, missing) as fh:
        try:
            data = fh.read(max_bytes + 1)
        except OSError as exc:
            raise ConfigError(located(path, None, f"cannot read: {exc.strerror or exc}")
                              ) from None
    if len(data) > max_bytes:
        raise ConfigError(located(path, None, f"larger than {max_bytes >> 20} MB: too large "
                                  "for this kind of file"))
    return data


def read_text(path: str | Path, max_bytes: int = MAX_TEXT_BYTES,
              missing: str = "file not found") -> str:
    """The UTF-8 text of the regular file ``path`` (:func:`read_bytes`)."""
    data = read_bytes(path, max_bytes, missing)
    try:
        return data.decode()
    except UnicodeDecodeError as exc:
        raise ConfigError(located(path, None, f"not UTF-8 text (byte {exc.start})")) from None


def read_json(path: str | Path, missing: str = "file not found") -> Any:
    """The JSON of the regular file ``path`` (:func:`read_text`, at most
    :data:`MAX_JSON_BYTES`); ConfigError ``PATH: line N: not valid JSON: WHY`` otherwise."""
    text = read_text(path, MAX_JSON_BYTES, missing)
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise ConfigError(located(path, f"line {exc.lineno}", f"not valid JSON: {exc.msg}")
                          ) from None
    except RecursionError:
        raise ConfigError(located(path, None, "not valid JSON: nested too deep")) from None
