"""Where numba keeps compiled code, keyed on the sources that compiled code comes from.

numba's ``cache=True`` invalidates a cached function only when *its own* file changes, not when
a function it inlines from another file changes. Everything numba compiles lives in
``ddmr.kernel``, so the cache directory is keyed on a digest of this package's sources (and
ddmr's version): an edit to a law, the loop or the model starts a fresh cache, while an edit to
the CLI, the docs, a report or a figure recompiles nothing. Compositions that include a plug-in
law add that law's sources to their own key (``ddmr.kernel.assemble``).

``NUMBA_CACHE_DIR`` set by the user wins (then nothing here changes numba's configuration).
"""

from __future__ import annotations

import hashlib
import os
import tempfile
from functools import lru_cache
from pathlib import Path

__all__ = ["kernel_digest", "cache_root", "configure", "first_compile_notice"]

_KERNEL_DIR = Path(__file__).resolve().parent


@lru_cache(maxsize=1)
def kernel_digest() -> str:
    """A digest of every source file of ``ddmr.kernel`` (names and contents)."""
    digest = hashlib.sha256()
    for path in sorted(_KERNEL_DIR.rglob("*.py")):
        digest.update(str(path.relative_to(_KERNEL_DIR)).encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()[:16]


def _writable(directory: Path) -> bool:
    try:
        directory.mkdir(parents=True, exist_ok=True)
        probe = directory / f".write-probe-{os.getpid()}"
        probe.write_bytes(b"")
        probe.unlink()
        return True
    except OSError:
        return False


@lru_cache(maxsize=1)
def cache_root() -> Path:
    """The directory of this kernel's compiled code (and of its generated compositions)."""
    from ddmr._version import __version__

    user = os.environ.get("NUMBA_CACHE_DIR")
    if user:
        return Path(user)
    key = f"{__version__}-{kernel_digest()}"
    base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "ddmr" / "numba"
    directory = base / key
    if not _writable(directory):
        directory = Path(tempfile.gettempdir()) / "ddmr-numba" / key
        directory.mkdir(parents=True, exist_ok=True)
    return directory


def configure() -> None:
    """Point numba's cache at ``cache_root()`` (before any compiled function is defined)."""
    if os.environ.get("NUMBA_CACHE_DIR"):
        return
    import numba

    numba.config.CACHE_DIR = str(cache_root())


def first_compile_notice() -> bool:
    """True the first time this kernel version runs on this machine (its cache is empty), so
    that a command can say that compiling takes a while."""
    return not any(cache_root().glob("*.nbi"))
