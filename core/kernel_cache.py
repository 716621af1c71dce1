"""Where the compiled kernels live: one cache per machine, shared by every checkout and virtual
environment of the same code.

numba caches each ``cache=True`` kernel in a folder derived from the *absolute path* of its
source file, so a second clone, a new virtual environment, an installed wheel or a CI rerun on
the same machine never finds what an earlier one compiled. socsim locates its kernels instead by
content (:class:`ContentLocator`, put first in numba's list of cache locators):

* the folder is :func:`cache_root` / :func:`cache_key` / the source file's path *inside*
  ``core`` (``controllers/agent.py`` is the same place in every checkout);
* the key is the hash of ``core``'s sources (:func:`core._source_hash`: numba would not notice
  an edit of a kernel's callee in another file), numba's version and the CPU (its name and
  features: machine code for one CPU may not run on another);
* a kernel's freshness stamp is the hash of its source file's content, not its modification
  time, so a fresh clone's files (new mtimes) still match.

The root is, in order: ``NUMBA_CACHE_DIR`` as the user set it (used as it is, unkeyed, as numba
documents it), ``SOCSIM_KERNEL_CACHE`` (keyed folders inside), or the user's cache folder by
platform convention (``platformdirs``: ``~/.cache/socsim/kernels`` on Linux). Keyed folders not
used for :data:`PRUNE_AFTER_DAYS` days are removed, the :data:`KEEP_NEWEST` most recent always kept.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import time
from pathlib import Path

KEEP_NEWEST = 4
PRUNE_AFTER_DAYS = 14
STAMP = "last-used"

_PACKAGE_DIR = Path(__file__).resolve().parent


def cpu_tag() -> str:
    """The CPU the kernels are compiled for: LLVM's host name and a hash of its features."""
    import llvmlite.binding as llvm

    features = llvm.get_host_cpu_features().flatten()
    return f"{llvm.get_host_cpu_name()}-{hashlib.sha1(features.encode()).hexdigest()[:8]}"


def cache_key(source_hash: str) -> str:
    """The keyed folder's name: sources, numba's version, the CPU."""
    import numba

    return f"{source_hash}-numba{numba.__version__}-{cpu_tag()}"


def cache_root() -> tuple[Path, bool]:
    """The root folder and whether keyed folders go inside it (False: the user's NUMBA_CACHE_DIR)."""
    if os.environ.get("NUMBA_CACHE_DIR"):
        return Path(os.environ["NUMBA_CACHE_DIR"]), False
    if os.environ.get("SOCSIM_KERNEL_CACHE"):
        return Path(os.environ["SOCSIM_KERNEL_CACHE"]), True
    import platformdirs

    return Path(platformdirs.user_cache_dir("socsim")) / "kernels", True


def prune(root: Path, keep: str, now: float | None = None) -> list[Path]:
    """Remove the keyed folders of ``root`` unused for PRUNE_AFTER_DAYS days (by their stamp),
    except ``keep`` and the KEEP_NEWEST most recently used; returns the removed folders."""
    now = time.time() if now is None else now
    folders = []
    for path in root.iterdir() if root.is_dir() else ():
        stamp = path / STAMP
        if path.is_dir() and path.name != keep and stamp.exists():
            folders.append((stamp.stat().st_mtime, path))
    folders.sort(reverse=True)
    removed = []
    for used, path in folders[KEEP_NEWEST - 1:]:
        if now - used > PRUNE_AFTER_DAYS * 86400:
            shutil.rmtree(path, ignore_errors=True)
            removed.append(path)
    return removed


def _content_stamp(path: str) -> str:
    with open(path, "rb") as f:
        return hashlib.sha256(f.read()).hexdigest()


def make_locator(cache_dir: Path):
    """numba's cache locator for the kernels of ``core``, rooted at ``cache_dir``."""
    from numba.core.caching import _CacheLocator

    class ContentLocator(_CacheLocator):
        """A kernel of ``core`` cached under ``cache_dir`` by its path inside the package,
        stamped with its source file's content hash."""

        def __init__(self, py_func, py_file):
            self._py_file = py_file
            self._lineno = py_func.__code__.co_firstlineno
            relative = Path(py_file).resolve().relative_to(_PACKAGE_DIR)
            self._cache_path = str(cache_dir / relative.parent / relative.stem)

        def get_cache_path(self):
            return self._cache_path

        def get_source_stamp(self):
            return _content_stamp(self._py_file)

        def get_disambiguator(self):
            return str(self._lineno)

        @classmethod
        def from_function(cls, py_func, py_file):
            try:
                Path(py_file).resolve().relative_to(_PACKAGE_DIR)
            except (ValueError, OSError):
                return None  # not a kernel of core: numba's own locators
            self = cls(py_func, py_file)
            try:
                self.ensure_cache_path()
            except OSError:
                return None  # read-only: numba's own locators
            return self

    return ContentLocator


CACHE_DIR: Path | None = None
"""The folder this process caches core's kernels in (None: numba's own default locations)."""


def configure(source_hash: str) -> Path | None:
    """Point numba's cache for core's kernels at the machine-wide folder (once, at import of core,
    before any kernel is compiled); returns the folder, None where no folder is writable."""
    global CACHE_DIR
    root, keyed = cache_root()
    key = cache_key(source_hash) if keyed else ""
    cache_dir = root / key if keyed else root
    try:
        cache_dir.mkdir(parents=True, exist_ok=True)
        if keyed:
            (cache_dir / STAMP).touch()
            prune(root, key)
    except OSError:
        return None
    import numba
    from numba.core import caching

    impl = getattr(caching, "CacheImpl", None) or caching._CacheImpl  # renamed in numba 0.61
    numba.config.CACHE_DIR = str(cache_dir)  # anything else cached (not core) goes there too
    locator = make_locator(cache_dir)
    impl._locator_classes = [locator] + [c for c in impl._locator_classes if c.__name__ != locator.__name__]
    CACHE_DIR = cache_dir
    return cache_dir
