"""When a cached kernel is stale: whenever any source file of this package has changed.

numba's on-disk cache (``cache=True``) checks only the file a function is
written in. A compiled kernel carries the compiled code of every kernel it
calls, so after an upgrade that changes a callee in another file, numba
would keep loading the caller's old machine code, callee and all: the run
would mix two versions of the model without saying so. The locator here
keeps numba's choice of cache directory but stamps every kernel of the
package with one digest of all the package's sources, so a change to any of
them recompiles every kernel, and an unchanged tree still loads from the
cache.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

from numba.core import caching

__all__ = ["sources_digest", "stamp_package"]

# numba's cache implementation, whose locator classes are tried in order (``_CacheImpl`` in older numba).
_CACHE_IMPL = getattr(caching, "CacheImpl", None) or caching._CacheImpl


def sources_digest(package: Path) -> bytes:
    """SHA-256 over the names and contents of the ``*.py`` files directly in ``package``."""
    h = hashlib.sha256()
    for path in sorted(package.glob("*.py")):
        h.update(path.name.encode())
        h.update(b"\0")
        h.update(path.read_bytes())
    return h.digest()


def stamp_package(package: Path) -> None:
    """Make numba stamp each cached function of ``package`` with :func:`sources_digest`.

    Functions of other files keep numba's own locators. Calling it again for
    the same package does nothing.
    """
    package = package.resolve()
    locators = _CACHE_IMPL._locator_classes
    if any(getattr(c, "package", None) == package for c in locators):
        return
    defaults = tuple(locators)
    digest = sources_digest(package)

    class PackageStamped(caching._CacheLocator):
        """numba's usual locator for the function, with the package's digest as its freshness stamp."""

        def __init__(self, usual: caching._CacheLocator):
            self._usual = usual
            # numba's warning that a function cannot be cached names its file through the locator
            self._py_file = usual._py_file

        def ensure_cache_path(self) -> None:
            self._usual.ensure_cache_path()

        def get_cache_path(self) -> str:
            return self._usual.get_cache_path()

        def get_disambiguator(self) -> str:
            return self._usual.get_disambiguator()

        def get_source_stamp(self) -> bytes:
            return digest

        @classmethod
        def from_function(cls, py_func, py_file):
            if Path(py_file).resolve().parent != package:
                return None
            for usual in defaults:
                found = usual.from_function(py_func, py_file)
                if found is not None:
                    return cls(found)
            return None

    PackageStamped.package = package
    locators.insert(0, PackageStamped)
