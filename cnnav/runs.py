"""Run directories: one fresh directory per command that writes results, files written atomically.

A run directory holds ``config.yaml`` (the resolved config), ``manifest.json`` (cnnav version,
git commit, seed, command line, start and end time, status, and the writing process: pid, host
and start time, so that a run whose process is gone reads as ``died``, not ``running``:
:func:`read_manifest`) and the command's results. An existing non-empty directory is never
written into.
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import errno
import json
import os
import signal
import socket
import subprocess
import sys
import tempfile
import threading
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from cnnav import __version__
from cnnav.errors import CnnavError
from cnnav.userfiles import kind_of


def file_mode() -> int:
    """The mode of a new file under the process's umask (0666 & ~umask): what ``open`` gives,
    and what the atomic writers give their temporary files (``mkstemp`` makes them 0600)."""
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


def atomic_write_bytes(path: Path, data: bytes) -> Path:
    """Write ``data`` to ``path`` through a temporary file and ``os.replace`` (never half a
    file), with the mode of a new file under the umask (:func:`file_mode`)."""
    return atomic_write_files([(path, data)])[0]


def atomic_write_files(items: list[tuple[Path, bytes]], fsync: bool = True) -> list[Path]:
    """Write several files, each as :func:`atomic_write_bytes` does: every temporary file is
    written and synced first, then they replace their targets in order, so a kill leaves each
    file whole and the window between the first and the last replacement is a few system
    calls (the temporaries not yet renamed are then left behind, ``.NAME.*.tmp``).
    ``fsync=False``: not synced (each file still whole after a kill of the process, which
    hands its data to the kernel; only a power cut could lose it), for files rewritten often."""
    temps: list[tuple[str, Path]] = []
    try:
        for path, data in items:
            path = Path(path)
            path.parent.mkdir(parents=True, exist_ok=True)
            fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
            temps.append((tmp, path))
            with os.fdopen(fd, "wb") as fh:
                fh.write(data)
                fh.flush()
                os.fchmod(fh.fileno(), file_mode())
                if fsync:
                    os.fsync(fh.fileno())
        for tmp, path in temps:
            os.replace(tmp, path)
    except BaseException as exc:
        for tmp, _ in temps:
            Path(tmp).unlink(missing_ok=True)
        if isinstance(exc, OSError) and exc.filename is None and exc.errno is not None:
            # a write into the open file: name the file (a full disk's message says where)
            raise OSError(exc.errno, exc.strerror, str(path)) from exc
        raise
    return [path for _, path in temps]


def rewrite_in_place(path: Path, data: bytes) -> bool:
    """Overwrite the file ``path`` with ``data`` in the blocks it has (no new space is
    needed), synced; False (nothing written) if it has not enough of them. Not atomic: for
    a disk too full for :func:`atomic_write_bytes`'s temporary file."""
    try:
        fd = os.open(path, os.O_WRONLY)
    except OSError:
        return False
    try:
        if os.fstat(fd).st_blocks * 512 < len(data):
            return False
        os.pwrite(fd, data, 0)
        os.ftruncate(fd, len(data))
        os.fsync(fd)
        return True
    except OSError:
        return False
    finally:
        os.close(fd)


@contextlib.contextmanager
def signals_held():
    """SIGINT and SIGTERM held back (delivered on exit) for a few system calls that must
    not be cut, such as the clean-up of a run directory that could not be made whole."""
    held = {signal.SIGINT, signal.SIGTERM}
    previous = signal.pthread_sigmask(signal.SIG_BLOCK, held)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, previous)


class BackgroundWriter:
    """Writes batches of files (:func:`atomic_write_files`) in a thread, so that the caller
    goes on while they are serialized and synced to disk: one batch at a time (``submit``
    first waits for the one before), in order; ``close`` waits for the last. A batch's error
    is raised by the next ``submit`` or by ``close``."""

    def __init__(self) -> None:
        self._thread: threading.Thread | None = None
        self._error: BaseException | None = None

    def submit(self, batch: Callable[[], list[tuple[Path, bytes]]]) -> None:
        """Write the files ``batch()`` returns (called in the thread: it must only read
        values that no longer change)."""
        self.close()

        def write() -> None:
            try:
                atomic_write_files(batch())
            except BaseException as exc:  # handed to the caller's next call
                self._error = exc

        self._thread = threading.Thread(target=write, name="cnnav-writer", daemon=True)
        self._thread.start()

    def close(self) -> None:
        """Wait for the batch in flight; raise its error, if it had one."""
        if self._thread is not None:
            self._thread.join()
            self._thread = None
        if self._error is not None:
            error, self._error = self._error, None
            raise error


def atomic_write_text(path: Path, text: str) -> Path:
    return atomic_write_bytes(path, text.encode())


def strict_json(obj: Any, **kw) -> str:
    """``obj`` as strict JSON: a NaN or an infinity (which JSON cannot carry; ``json`` would
    write a bare ``NaN``) raises ValueError instead of making a file no JSON parser reads."""
    try:
        return json.dumps(obj, allow_nan=False, **kw)
    except ValueError as exc:
        raise ValueError(f"{exc}: a NaN or infinity reached a JSON writer") from None


def atomic_write_json(path: Path, obj: Any) -> Path:
    return atomic_write_text(path, strict_json(obj, indent=2, sort_keys=False) + "\n")


def now() -> str:
    """The local time, ISO 8601 to the second (the manifest's times)."""
    return _dt.datetime.now(_dt.UTC).astimezone().isoformat(timespec="seconds")


def git_commit(start: Path | None = None) -> str | None:
    """The commit of the cnnav checkout (``+dirty`` if modified), or None outside git."""
    here = Path(start or Path(__file__).resolve().parent)
    try:
        rev = subprocess.run(
            ["git", "rev-parse", "HEAD"], cwd=here, capture_output=True, text=True, timeout=5
        )
        if rev.returncode != 0:
            return None
        dirty = subprocess.run(
            ["git", "status", "--porcelain", "--untracked-files=no"],
            cwd=here, capture_output=True, text=True, timeout=5,
        )
        return rev.stdout.strip() + ("+dirty" if dirty.stdout.strip() else "")
    except (OSError, subprocess.SubprocessError):
        return None


def _process_start(pid: int) -> str | None:
    """When process ``pid`` started, as ``<boot id>:<clock ticks since boot>`` (Linux
    ``/proc``; None elsewhere or if there is no such process): with the pid and the host it
    names one process, even after the pid is reused or the machine rebooted."""
    try:
        boot = Path("/proc/sys/kernel/random/boot_id").read_text().strip()
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return None
    # the fields after the command name, which is in parentheses and may hold spaces
    return f"{boot}:{stat.rpartition(')')[2].split()[19]}"


def _process_state(pid: int) -> str | None:
    """The state letter of process ``pid`` (``R``, ``S``, ``Z`` for a zombie, ...; Linux
    ``/proc``; None elsewhere or if there is no such process)."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return None
    return stat.rpartition(")")[2].split()[0]


def this_process() -> dict[str, Any]:
    """The manifest's ``process``: pid, host and start (:func:`_process_start`) of this one."""
    pid = os.getpid()
    return {"pid": pid, "host": socket.gethostname(), "started": _process_start(pid)}


def process_alive(process: dict[str, Any] | None) -> bool | None:
    """Whether the process a manifest names still runs: None when it cannot be told (no
    ``process`` recorded, or another host), else False if no process has its pid, or one
    that started at another time (the pid was reused)."""
    if not isinstance(process, dict) or process.get("host") != socket.gethostname():
        return None
    pid = process.get("pid")
    if not isinstance(pid, int) or pid <= 0:
        return None
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # another user's process has that pid
        pass
    if _process_state(pid) in ("Z", "X"):  # killed, not yet reaped by its parent: gone
        return False
    started = process.get("started")
    now_started = _process_start(pid)
    if started is not None and now_started is not None:
        return started == now_started
    return True


#: the manifest status of a run whose process is gone without writing its end (SIGKILL, a
#: crash, a power cut): what :func:`read_manifest` reports instead of ``running``
DIED = "died"


def read_manifest(run_dir: Path | str) -> dict[str, Any] | None:
    """A run directory's manifest (None if it has no readable one), its ``status`` as it is
    now: ``died`` for a run that says ``running`` whose process is gone (the status written
    is kept as ``status_written``)."""
    try:
        m = json.loads((Path(run_dir) / "manifest.json").read_text())
    except (OSError, ValueError):
        return None
    if not isinstance(m, dict):
        return None
    if m.get("status") == "running" and process_alive(m.get("process")) is False:
        m = {**m, "status": DIED, "status_written": "running"}
    return m


def still_running(manifest: dict[str, Any] | None) -> str | None:
    """``pid N on HOST`` if the manifest's run is running now (its process is alive on this
    host), else None (also when that cannot be told)."""
    if not manifest or manifest.get("status") != "running":
        return None
    p = manifest.get("process")
    return f"pid {p['pid']} on {p['host']}" if process_alive(p) else None


#: the errors of writing that are the place's, not cnnav's (a full disk, a read-only
#: filesystem, no permission, a quota, an I/O error): reported as one line, not a traceback
WRITE_ERRNOS = frozenset({errno.ENOSPC, errno.EDQUOT, errno.EROFS, errno.EACCES, errno.EPERM,
                          errno.EFBIG, errno.EIO})


def write_problem(exc: OSError, where: Path | str | None = None) -> str:
    """One line for a failed write: ``PATH: cannot write: REASON``, the path the error names
    (else ``where``); a full disk says so."""
    path = exc.filename or where
    reason = exc.strerror or str(exc)
    if exc.errno in (errno.ENOSPC, errno.EDQUOT):
        reason += " (the disk is full)" if exc.errno == errno.ENOSPC else " (over the quota)"
    return f"{path}: cannot write: {reason}" if path else f"cannot write: {reason}"


def check_run_dir(path: Path | str, flag: str) -> Path:
    """``flag PATH`` names an existing directory (a run's), or CnnavError says what it is."""
    p = Path(path)
    if not p.exists():
        raise CnnavError(f"{flag} {p}: not found")
    if not p.is_dir():
        raise CnnavError(f"{flag} {p}: not a directory (give a run's directory)")
    return p


def fresh_run_dir(base: Path | str, command: str, out: Path | str | None = None) -> Path:
    """Create and return a new run directory.

    With ``out``: that directory, which must not exist or be empty. Without: ``base/<UTC
    timestamp>-<command>``, with ``-2``, ``-3``... appended if that name is taken.
    """
    return _fresh_run_dir(base, command, out)[0]


def _fresh_run_dir(base: Path | str, command: str, out: Path | str | None
                   ) -> tuple[Path, list[Path]]:
    """:func:`fresh_run_dir`, and the directories it made, deepest first."""
    if out is not None:
        path = Path(out)
        if path.exists() and not path.is_dir():
            what = kind_of(path.stat().st_mode)
            raise CnnavError(f"--out {path}: exists and is {what}, not a directory; cnnav "
                             "writes a run into a new or an empty directory")
        if path.exists() and any(path.iterdir()):
            raise CnnavError(
                f"--out {path}: exists and is not empty; cnnav never overwrites a run "
                "(choose another directory or remove it)"
            )
        return path, _make_dirs(path, "--out")
    stamp = _dt.datetime.now(_dt.UTC).strftime("%Y%m%d-%H%M%S")
    base = Path(base)
    made = _make_dirs(base, "output_dir")
    for i in range(1, 10_000):
        path = base / (f"{stamp}-{command}" + (f"-{i}" if i > 1 else ""))
        try:
            path.mkdir()
            return path, [path, *made]
        except FileExistsError:
            continue
        except OSError as exc:
            _remove_dirs(made)
            raise CnnavError(f"output_dir {base}: cannot create a run directory in it: "
                             f"{exc.strerror or exc}") from None
    raise CnnavError(f"{base}: cannot create a fresh run directory")


def _make_dirs(path: Path, flag: str) -> list[Path]:
    """``path`` and its missing parents made; those made, deepest first (none made if it
    fails: CnnavError naming ``flag``)."""
    made = [p for p in (path, *path.parents) if not p.exists()]
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        _remove_dirs(made)
        raise CnnavError(f"{flag} {path}: cannot create the directory: "
                         f"{exc.strerror or exc}") from None
    return made


def _remove_dirs(dirs: list[Path]) -> None:
    for p in dirs:  # deepest first; only if empty
        with contextlib.suppress(OSError):
            p.rmdir()


@dataclass
class Run:
    """An open run directory. Use as a context manager: the manifest's end time and status are
    written on exit, also on Ctrl-C or an error (status ``interrupted`` / ``failed``)."""

    path: Path
    seed: int
    command: str
    argv: list[str] = field(default_factory=lambda: list(sys.argv))
    started: str = field(default_factory=now)
    extra: dict[str, Any] = field(default_factory=dict)
    #: set by a job that stopped early on its own terms (e.g. "interrupted" after Ctrl-C was
    #: caught and everything saved); otherwise the status follows how the block exited
    status: str | None = None
    #: the process writing the run (:func:`this_process`), to tell a run that died
    process: dict[str, Any] = field(default_factory=this_process)

    @classmethod
    def create(cls, config, command: str, out: Path | str | None = None, **extra) -> Run:
        """A fresh run directory for ``command`` with ``config.yaml`` and a first manifest.
        Whole or not at all: if writing them fails (a full disk, a read-only filesystem) or
        is interrupted (Ctrl-C, SIGTERM), what it made is removed (a directory that was
        there, empty, is left empty) before the error is raised, a CnnavError naming the
        place for a failed write."""
        path, made = _fresh_run_dir(config.output_dir, command, out)
        try:
            run = cls(path=path, seed=config.seed, command=command, extra=dict(extra))
            atomic_write_text(path / "config.yaml", config.to_yaml())
            run.write_manifest(status="running")
        except BaseException as exc:
            with signals_held():
                for name in ("config.yaml", "manifest.json"):
                    for f in (path / name, *path.glob(f".{name}.*.tmp")):
                        with contextlib.suppress(OSError):
                            f.unlink()
                _remove_dirs(made)
            if isinstance(exc, OSError) and exc.errno in WRITE_ERRNOS:
                flag = "--out" if out is not None else "output_dir"
                raise CnnavError(f"{flag} {path}: cannot write the run: "
                                 f"{exc.strerror or exc}") from None
            raise
        return run

    @classmethod
    def reopen(cls, path: Path | str, command: str) -> Run:
        """Continue the ``command`` run in ``path`` (``--resume``): the manifest keeps its
        start time, adds this one to ``resumed`` and says ``running`` again. A run still
        running in another process is refused."""
        path = Path(path)
        m = read_manifest(path)
        if m is None:
            raise CnnavError(f"--resume {path}: not a run directory (no readable "
                             "manifest.json)")
        if m.get("command") != command:
            raise CnnavError(f"--resume {path}: a {m.get('command')!r} run, not {command!r}")
        if who := still_running(m):
            raise CnnavError(f"--resume {path}: still running ({who}); stop it first")
        base = set(cls(path=path, seed=0, command=command).manifest("x")) | {"status_written"}
        extra = {k: v for k, v in m.items() if k not in base}
        extra["resumed"] = [*m.get("resumed", []), now()]
        run = cls(path=path, seed=m["seed"], command=command, started=m["started"], extra=extra)
        run.write_manifest(status="running")
        return run

    def manifest(self, status: str, ended: str | None = None) -> dict[str, Any]:
        return {
            "cnnav_version": __version__,
            "git_commit": git_commit(),
            "command": self.command,
            "command_line": self.argv,
            "seed": self.seed,
            "started": self.started,
            "ended": ended,
            "status": status,
            "process": self.process,
            **self.extra,
        }

    def write_manifest(self, status: str, ended: str | None = None) -> None:
        """The manifest, written atomically; on a full disk, where a new file cannot be
        made, rewritten in the space the last one holds (:func:`rewrite_in_place`), so that
        a run that failed for want of space still says ``failed``."""
        path = self.path / "manifest.json"
        data = (strict_json(self.manifest(status, ended), indent=2) + "\n").encode()
        try:
            atomic_write_bytes(path, data)
        except OSError as exc:
            if exc.errno not in (errno.ENOSPC, errno.EDQUOT) or not rewrite_in_place(path, data):
                raise

    def __enter__(self) -> Run:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        """The manifest's end; a write that failed for the place's reasons
        (:data:`WRITE_ERRNOS`: a full disk, ...) is raised as one CnnavError line, the run
        marked failed (every file written before it is whole: each was written
        atomically; a log is cut where the disk filled up)."""
        if exc_type is None:
            status = self.status or "complete"
        elif issubclass(exc_type, KeyboardInterrupt):
            status = "interrupted"
        else:
            status = "failed"
        place = isinstance(exc, OSError) and exc.errno in WRITE_ERRNOS
        try:
            self.write_manifest(status=status, ended=now())
        except OSError as again:
            if not place or again.errno not in WRITE_ERRNOS:
                raise
        if place:
            raise CnnavError(f"{write_problem(exc, self.path)}; the run {self.path} is marked "
                             "failed") from None
