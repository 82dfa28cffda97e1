"""Output directories that hold one complete result, or none with the previous one beside them.

Every directory ddmr creates holds a marker file ``.ddmr-output`` (JSON: ``kind`` — run,
compare, reproduce or sweep —, ``name``, ``state``, ``pid``). ``--out`` refuses ``/``, the home
directory and every directory that contains it, a directory that contains the working
directory (for outputs that replace their directory), and a non-empty directory without the
marker or with another kind's, unless ``force`` (``--force``).

``stage`` (``ddmr run``, ``ddmr reproduce``) writes into a temporary sibling
``<out>.tmp-<pid>-<hex>``; ``Staging.commit`` fsyncs its files and directories, renames an
existing ``<out>`` to ``<out>.old-<pid>-<hex>``, renames the new one to ``<out>``, fsyncs the
parent and removes the old one. So at any instant ``<out>`` holds one complete result, or none
with the old one recoverable beside it. ``stage(..., in_place=True)`` (``ddmr compare``, whose
files record their own paths) moves the old directory aside first and writes into a fresh
``<out>`` marked ``state = "writing"`` until the commit.

``recover`` — run by every ``stage`` and ``claim`` — handles what a killed process (one whose
pid no longer runs) left of ``<out>``: a temporary directory is removed (its run never
finished), so is an ``<out>`` still marked ``writing``; an old directory is renamed back to
``<out>`` when ``<out>`` is missing (the killed run had not finished: roll back), and removed
otherwise. ``claim`` (``ddmr sweep``) checks ``--out`` and marks it; the sweep writes into it.
"""

from __future__ import annotations

import atexit
import contextlib
import errno
import fnmatch
import json
import os
import re
import secrets
import shutil
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ddmr.errors import UserError
from ddmr.sim.files import atomic_write_text

__all__ = ["MARKER", "KINDS", "Staging", "stage", "staged", "claim", "recover", "read_marker",
           "check_out", "fsync_tree"]

MARKER = ".ddmr-output"
KINDS = ("run", "compare", "reproduce", "sweep")
_REPLACED = ("run", "compare", "reproduce")  # kinds whose directory is replaced as a whole
_LEFTOVER = re.compile(r"\.(tmp|old)-(\d+)-([0-9a-f]{8})")
# directories written before the marker existed: (files that must be there, names allowed)
_LEGACY = {
    "run": (("result.h5", "summary.json"), ("result.h5", "summary.json", "*.png", "robot.gif",
                                            ".*.tmp*")),
    "compare": (("comparison.json",), ("comparison.*", "figures", ".*.tmp*")),
    "reproduce": (("claims.json", "report.html"), ("claims.json", "report.html", "*.png",
                                                   ".*.tmp*")),
    "sweep": (("sweep.json",), ("*",)),
}


# ---------------------------------------------------------------------------------------------
# markers

def read_marker(directory: Path) -> dict[str, Any] | None:
    """The marker of ``directory`` (None when it has none; ``{}`` when it is unreadable)."""
    try:
        data = json.loads((directory / MARKER).read_text(encoding="utf-8"))
    except FileNotFoundError:
        return None
    except (OSError, ValueError):
        return {}
    return data if isinstance(data, dict) else {}


def _marker_text(kind: str, name: str, state: str) -> str:
    data = {"ddmr": "output", "kind": kind, "name": name, "state": state, "pid": os.getpid()}
    return json.dumps(data) + "\n"


def _write_marker(directory: Path, kind: str, name: str, state: str) -> None:
    atomic_write_text(directory / MARKER, _marker_text(kind, name, state))


def _new_marked_dir(directory: Path, kind: str, name: str) -> None:
    """Create ``directory`` with its marker (``writing``) at once: nothing reads a fresh
    directory, and recovery takes a half-written marker for the dead writer's it is."""
    directory.mkdir()
    (directory / MARKER).write_text(_marker_text(kind, name, "writing"), encoding="utf-8")


def _legacy_kind(directory: Path, names: list[str]) -> str | None:
    """The kind of an unmarked directory that an earlier ddmr wrote, judged by its files."""
    for kind, (required, allowed) in _LEGACY.items():
        if all(r in names for r in required) and all(
                any(fnmatch.fnmatchcase(n, pat) for pat in allowed) for n in names):
            return kind
    return None


def _kind_of(directory: Path) -> tuple[str | None, bool]:
    """(kind, empty) of an existing directory; kind None when ddmr did not write it."""
    names = os.listdir(directory)
    marker = read_marker(directory)
    if marker is not None:
        return marker.get("kind") or "unknown", False
    return (_legacy_kind(directory, names) if names else None), not names


# ---------------------------------------------------------------------------------------------
# checks

def _resolve(out: str | os.PathLike) -> Path:
    if not str(os.fspath(out)).strip():
        raise UserError("--out: empty path")
    try:
        return Path(out).expanduser().resolve()
    except (OSError, RuntimeError) as exc:  # a symlink loop, an unknown ~user
        raise UserError(f"--out {out}: cannot resolve the path: {exc}") from None


def _within(path: Path, directory: Callable[[], Path]) -> bool:
    """Whether ``directory()`` (the home or working directory) is ``path`` or inside it."""
    try:
        where = directory().resolve()
    except (OSError, RuntimeError, KeyError):
        return False  # none known: nothing to protect
    return path == where or path in where.parents


def check_out(out: str | os.PathLike, kind: str, *, force: bool = False) -> Path:
    """The absolute path ``out`` names, after refusing what a ``kind`` output must not use
    (``UserError`` naming ``--out``); ``force`` allows a foreign or other-kind directory."""
    path = _resolve(out)
    if path == Path(path.anchor):
        raise UserError(f"--out {out}: refusing to write into the root directory")
    if _within(path, Path.home):
        raise UserError(f"--out {out}: refusing to write into the home directory"
                        + ("" if path == Path.home().resolve() else " or one containing it"))
    if kind in _REPLACED and _within(path, Path.cwd):
        raise UserError(f"--out {out}: contains the working directory, which the {kind} "
                        f"would replace; give a subdirectory")
    if path.exists() and not path.is_dir():
        raise UserError(f"--out {out}: exists and is not a directory")
    if not path.is_dir() or force:
        return path
    try:
        found, empty = _kind_of(path)
    except OSError as exc:
        raise UserError(f"--out {out}: cannot read the directory: {exc.strerror}") from None
    what = "replace its contents" if kind in _REPLACED else "write into it"
    if found is None and not empty:
        raise UserError(f"--out {out}: a non-empty directory that ddmr did not create (no "
                        f"{MARKER} file); choose another --out, or --force to {what}")
    if found is not None and found != kind:
        raise UserError(f"--out {out}: holds a ddmr {found} output, not a {kind} one; choose "
                        f"another --out, or --force to {what}")
    return path


def _fail(out: Path, action: str, exc: OSError) -> UserError:
    return UserError(f"--out {out}: cannot {action}: {exc.strerror or exc}")


# ---------------------------------------------------------------------------------------------
# recovery

def _alive(pid: int) -> bool:
    """Whether process ``pid`` runs (a zombie counts; our own pid is an earlier process's)."""
    if pid == os.getpid() or pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _remove(path: Path) -> None:
    shutil.rmtree(path, ignore_errors=True)


def _dead_writer(marker: dict[str, Any] | None) -> bool:
    pid = (marker or {}).get("pid")
    return (bool(marker) and marker.get("state") == "writing" and isinstance(pid, int)
            and not _alive(pid))


def recover(out: str | os.PathLike) -> list[Path]:
    """Handle the leftovers of killed writers of ``out`` (see the module's docstring); return
    the paths removed or restored. Leftovers of processes that still run are left alone."""
    path = Path(out).expanduser().absolute()
    parent, name, handled = path.parent, path.name, []
    if not name or not parent.is_dir():
        return handled
    if path.is_dir() and _dead_writer(read_marker(path)):
        _remove(path)  # an in-place write that never finished
        handled.append(path)
    olds = []
    try:
        entries = list(os.scandir(parent))
    except OSError:
        return handled  # unreadable: the checks that follow say so
    for entry in entries:
        m = _LEFTOVER.fullmatch(entry.name[len(name):]) if entry.name.startswith(name) else None
        if m is None or not entry.is_dir(follow_symlinks=False) or _alive(int(m[2])):
            continue
        leftover = Path(entry.path)
        marker = read_marker(leftover)
        if marker is not None and marker.get("name", name) != name:
            continue  # another output's directory that only looks like a leftover
        if m[1] == "tmp" and (marker is not None or not os.listdir(leftover)):
            _remove(leftover)
            handled.append(leftover)
        elif m[1] == "old" and marker is not None:
            olds.append(leftover)
    olds.sort(key=lambda p: p.stat().st_mtime, reverse=True)
    if olds and not path.exists():
        with contextlib.suppress(OSError):
            os.rename(olds[0], path)  # roll back: the killed run had not finished
            handled.append(path)
            olds.pop(0)
    for old in olds:
        _remove(old)
        handled.append(old)
    return handled


# ---------------------------------------------------------------------------------------------
# durability

def _fsync(path: str, flags: int = os.O_RDONLY) -> None:
    try:
        fd = os.open(path, flags)
    except OSError:
        return  # e.g. a directory on a platform that cannot open one
    try:
        os.fsync(fd)
    except OSError:
        pass  # some file systems cannot fsync a directory; the data were synced
    finally:
        os.close(fd)


def fsync_tree(root: str | os.PathLike) -> None:
    """fsync every file and directory under ``root`` (deepest first), ``root`` included."""
    for top, _dirs, files in os.walk(root, topdown=False):
        for name in files:
            _fsync(os.path.join(top, name))
        _fsync(top)


# ---------------------------------------------------------------------------------------------
# staging

def _sibling(target: Path, what: str) -> Path:
    return target.with_name(f"{target.name}.{what}-{os.getpid()}-{secrets.token_hex(4)}")


@dataclass
class Staging:
    """A result being written: ``path`` is where to write, ``target`` where it will be."""

    path: Path
    target: Path
    kind: str
    old: Path | None = None  # the previous directory, once moved aside
    done: bool = field(default=False)

    def commit(self) -> None:
        """Make the written directory the output, durably; remove the previous one."""
        if self.done:
            return
        try:
            _write_marker(self.path, self.kind, self.target.name, "complete")
        except OSError as exc:
            raise _fail(self.target, "write", exc) from None
        fsync_tree(self.path)
        if self.path != self.target:
            self._swap()
        _fsync(str(self.target.parent))
        self._finish()
        if self.old is not None:
            _remove(self.old)

    def _swap(self) -> None:
        for _ in range(3):  # another writer of the same target may move it between our steps
            self.old = self._move_aside(self.target) or self.old
            try:
                os.rename(self.path, self.target)
                return
            except OSError as exc:
                if exc.errno not in (errno.ENOTEMPTY, errno.EEXIST):
                    raise _fail(self.target, "move the new directory into place", exc) from None
        raise UserError(f"--out {self.target}: another process keeps writing it")

    def _move_aside(self, target: Path) -> Path | None:
        if not target.exists():
            return None
        if (read_marker(target) or {}).get("name") != target.name:
            with contextlib.suppress(OSError):  # a forced foreign one: recovery must know it
                _write_marker(target, self.kind, target.name, "complete")
        old = _sibling(target, "old")
        try:
            os.rename(target, old)
        except FileNotFoundError:
            return None
        except OSError as exc:
            raise _fail(target, "move the previous output aside", exc) from None
        return old

    def discard(self) -> None:
        """Remove what was written; put the previous directory back if it was moved aside."""
        if self.done:
            return
        _remove(self.path)
        if self.old is not None and not self.target.exists():
            with contextlib.suppress(OSError):
                os.rename(self.old, self.target)
        self._finish()

    def _finish(self) -> None:
        self.done = True
        atexit.unregister(self.discard)


def stage(out: str | os.PathLike, kind: str, *, force: bool = False,
          in_place: bool = False) -> Staging:
    """Check ``out`` (``check_out``), recover it, and make a fresh marked directory to write
    the ``kind`` output into: a temporary sibling, or ``out`` itself with the previous one moved
    aside (``in_place``). Not committed when the process exits: it is discarded."""
    target = check_out(out, kind, force=force)
    recover(target)
    target = check_out(out, kind, force=force)  # a restored directory is checked as well
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise _fail(target, "create its parent directory", exc) from None
    staging = Staging(path=target if in_place else _sibling(target, "tmp"), target=target,
                      kind=kind)
    try:
        if in_place:  # made beside it, then renamed: <out> never lacks its marker
            staging.old = staging._move_aside(target)
            fresh = _sibling(target, "tmp")
            _new_marked_dir(fresh, kind, target.name)
            os.rename(fresh, target)
        else:
            _new_marked_dir(staging.path, kind, target.name)
    except OSError as exc:
        staging.discard()
        raise _fail(target, "create the output directory" if in_place else "create a directory "
                    "beside it", exc) from None
    atexit.register(staging.discard)
    return staging


@contextlib.contextmanager
def staged(out: str | os.PathLike, kind: str, *, force: bool = False) -> Iterator[Path]:
    """``with staged(out, "run") as tmp:`` write into ``tmp``; committed to ``out`` when the
    block ends normally, discarded when it raises."""
    staging = stage(out, kind, force=force)
    try:
        yield staging.path
        staging.commit()
    except BaseException:
        staging.discard()  # puts the previous directory back if the commit moved it aside
        raise


def claim(out: str | os.PathLike, kind: str, *, force: bool = False) -> Path:
    """Check ``out`` for a ``kind`` output written into in place over several runs (a sweep),
    create it and mark it; return its absolute path."""
    path = check_out(out, kind, force=force)
    recover(path)
    try:
        path.mkdir(parents=True, exist_ok=True)
        if read_marker(path) is None or force:
            _write_marker(path, kind, path.name, "complete")
    except OSError as exc:
        raise _fail(path, "create the directory", exc) from None
    return path
