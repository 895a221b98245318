"""pyrad's cache on disk of what every render of a scene would otherwise compute again: the
parsed .cal function files (rayinit.cal and the scene's) and the quadrics' bounding volume
hierarchy.

Building the LALR parser and parsing rayinit.cal cost about 0.2 s of every command that
evaluates a .cal expression, and the surface area heuristic build of the tutorial's genworm
(about 600 spheres and cones) 0.1 s; a 256x256 picture of the tutorial's image-based lighting
takes a few seconds, and reading either back costs a millisecond. An entry is named by a hash
of its inputs and of the sources of the code that made it, so a changed input or a changed
pyrad simply computes it anew. A cache that cannot be read or written is ignored (the value is
computed, as without it); only values computed without error are kept.

An entry is untrusted input: anyone who can write the directory could have written it. So it
is read by an unpickler that builds only the types ``allowed`` names (no other class or
function is ever looked up, so reading cannot run code), and ``accept`` checks the value's
whole structure before it is used (a parsed .cal file reaches the .cal compiler's generated
source; pyrad.cal.parser.valid_definitions).

Where: $PYRAD_CACHE_DIR, else $XDG_CACHE_HOME/pyrad, else ~/.cache/pyrad; PYRAD_CACHE_DIR=""
turns it off.
"""

from __future__ import annotations

import hashlib
import io
import os
import pickle
from functools import lru_cache
from pathlib import Path
from typing import Callable, Iterable

CACHE_VARIABLE = "PYRAD_CACHE_DIR"
FORMAT = b"pyrad-disk-cache-1"
PYRAD = Path(__file__).parent


def cache_root() -> Path | None:
    """pyrad's cache directory (not made here), or None when caching is turned off."""
    explicit = os.environ.get(CACHE_VARIABLE)
    if explicit is not None:
        return Path(explicit) if explicit.strip() else None
    base = os.environ.get("XDG_CACHE_HOME", "").strip()
    return (Path(base) if base else Path.home() / ".cache") / "pyrad"


@lru_cache(maxsize=None)
def _code_fingerprint(sources: tuple[str, ...]) -> bytes:
    digest = hashlib.sha256(FORMAT)
    for name in sources:
        digest.update((PYRAD / name).read_bytes())
    return digest.digest()


def _entry(kind: str, sources: tuple[str, ...], parts: Iterable[bytes]) -> Path | None:
    root = cache_root()
    if root is None:
        return None
    digest = hashlib.sha256(_code_fingerprint(sources))
    for part in parts:
        digest.update(len(part).to_bytes(8, "little"))
        digest.update(part)
    return root / kind / f"{digest.hexdigest()}.pickle"


class _AllowedUnpickler(pickle.Unpickler):
    """Builds only the (module, name) pairs it is given; anything else is refused."""

    def __init__(self, data: bytes, allowed: frozenset):
        super().__init__(io.BytesIO(data))
        self._allowed = allowed

    def find_class(self, module, name):
        if (module, name) not in self._allowed:
            raise pickle.UnpicklingError(f"{module}.{name} is not allowed in pyrad's cache")
        return super().find_class(module, name)


# what numpy arrays pickle as (numpy 1 and 2 module names)
NUMPY_ARRAYS = frozenset({("numpy.core.multiarray", "_reconstruct"),
                          ("numpy._core.multiarray", "_reconstruct"),
                          ("numpy.core.numeric", "_frombuffer"),
                          ("numpy._core.numeric", "_frombuffer"),
                          ("numpy", "ndarray"), ("numpy", "dtype")})


def cached(kind: str, sources: tuple[str, ...], parts: Iterable[bytes],
           compute: Callable[[], object], accept: Callable[[object], bool],
           allowed: frozenset = frozenset()) -> object:
    """``compute()``, or the value it gave the last time for the same ``parts`` (bytes) and
    the same code (``sources``: files under pyrad/), read from disk when it holds only the
    classes ``allowed`` names ((module, name) pairs; plain containers, numbers and strings
    need none) and ``accept`` takes it. ``kind`` is the entry's folder."""
    try:
        path = _entry(kind, sources, parts)
    except OSError:
        path = None
    if path is not None:
        try:
            value = _AllowedUnpickler(path.read_bytes(), allowed).load()
            if accept(value):
                return value
        except Exception:         # absent, unreadable or from an incompatible pyrad
            pass
    value = compute()
    if path is not None:
        _store(path, value)
    return value


def _store(path: Path, value: object) -> None:
    import tempfile         # only when an entry is written (its import costs ~20 ms)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        handle, temporary = tempfile.mkstemp(dir=path.parent, suffix=".tmp")
        try:
            with os.fdopen(handle, "wb") as out:
                pickle.dump(value, out, protocol=pickle.HIGHEST_PROTOCOL)
            os.replace(temporary, path)      # whole entries only, whoever reads at once
        except BaseException:
            os.unlink(temporary)
            raise
    except Exception:             # a read-only or full disk: computed again next time
        pass
