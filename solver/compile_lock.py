"""One compile of a cached numba kernel at a time, across processes.

numba's on-disk cache (``cache=True``) does not stop two processes that need the same
specialisation from both compiling it: on a fresh deployment, or a fresh checkout's test
suite, every Celery pool child, service and test process that first calls the
time-domain loop compiles it (~15-20 s of CPU each, for one contact law). Here the
compile of an expensive kernel is taken under a lock per kernel and signature: an
exclusive ``fcntl.flock`` on a file in numba's cache folder for that kernel. The first
process compiles and writes the cache; a process that asks meanwhile waits, then loads
what the first wrote (numba reads the cache index again at each compile). The operating
system releases the lock when its holder exits, killed or not; the next in line then
finds no cache entry and compiles.

The lock is held for the compile only, never while the kernel runs. Where ``fcntl`` is
missing, the kernel is not cached, numba's JIT is disabled or the cache folder cannot be
written, :func:`compile_once` does nothing and the call compiles as it always did.

A specialisation already in the cache is loaded without the lock and without numba's
registry refresh (:func:`load_cached`): numba's ``Cache.load_overload`` refreshes the
target and typing contexts first (imports and installs every typing and lowering
registry, ~0.25 s of CPU once per process), which a compile needs (numba's
``compile_extra`` refreshes them itself) but rebuilding cached machine code does not;
that needs numba's runtime (NRT) initialised, which is done here.
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import time
from collections.abc import Iterator
from typing import Any

try:
    import fcntl
except ImportError:  # pragma: no cover - not on POSIX
    fcntl = None  # type: ignore[assignment]

#: longest wait for another process's compile [s]: past it (a holder stopped, not dead)
#: this process compiles without the lock, as numba does without one
WAIT_LIMIT = 600.0
#: interval between attempts at a held lock [s]
POLL = 0.02


def compile_once(dispatcher: Any, *args: Any) -> None:
    """Compile (or load from numba's cache) the specialisation of ``dispatcher`` for the
    positional arguments ``args`` (the values the call will pass, typed as numba types
    them at a call), with any other process doing the same for the same kernel and
    signature in the same cache folder waiting for this one, or this one for it.

    Nothing happens when this process already holds the specialisation, or without a
    lock to take (see the module's docstring): the call then compiles as usual. Kernels
    decorated with :func:`locked` call this themselves on a call that needs a compile."""
    overloads = getattr(dispatcher, "overloads", None)
    if overloads is None:  # NUMBA_DISABLE_JIT: a plain Python function
        return
    try:
        signature = tuple(dispatcher.typeof_pyval(a) for a in args)
    except Exception:  # a value numba cannot type: the call raises its own error
        return
    if signature in overloads or load_cached(dispatcher, signature):
        return
    path = _lock_path(dispatcher, signature)
    if path is None:
        return
    with _locked(path):
        if load_cached(dispatcher, signature):  # written meanwhile by the lock's holder
            return
        try:
            dispatcher.compile(signature)
        except Exception:  # the call reports it (and types literal arguments itself)
            pass


def load_cached(dispatcher: Any, signature: tuple) -> bool:
    """Whether the specialisation of ``dispatcher`` (a ``cache=True`` numba kernel) for
    ``signature`` (a tuple of numba types) was found in numba's on-disk cache and added
    to the dispatcher, as a cache hit of numba's ``Dispatcher.compile`` does, without the
    registry refresh of numba's ``Cache.load_overload`` (the module's docstring): the
    runtime initialised, the cached library rebuilt, the function inserted into the
    target context and the overload added. False (nothing done) when it is not cached,
    the kernel has no disk cache, or numba's internals are not as expected (numba
    0.6x): the caller then compiles, or loads with the refresh, as numba does."""
    try:
        from numba.core.compiler_lock import global_compiler_lock
        from numba.core.runtime import rtsys

        cache = dispatcher._cache
        load = cache._load_overload  # numba's NullCache (cache=False) has none
        guard = cache._guard_against_spurious_io_errors
        targetctx = dispatcher.targetctx
        hits = dispatcher._cache_hits
    except (ImportError, AttributeError):
        return False
    with global_compiler_lock:
        if signature in dispatcher.overloads:
            return True
        rtsys.initialize(targetctx)  # what the compiled code allocates arrays with
        with guard():
            cres = load(signature, targetctx)
        if cres is None:
            return False
        if not cres.objectmode:
            targetctx.insert_user_function(cres.entry_point, cres.fndesc, [cres.library])
        dispatcher.add_overload(cres)
        hits[signature] += 1
    return True


def locked(dispatcher: Any) -> Any:
    """``dispatcher`` (a ``numba.njit`` kernel, returned as it is: callable from other
    compiled code as before), its calls from Python that find no compiled
    specialisation going through :func:`compile_once` first. numba's dispatcher looks
    up ``_compile_for_args`` on the object only when no specialisation matches the
    call's arguments, so a call that finds one costs nothing more."""
    original = getattr(dispatcher, "_compile_for_args", None)
    if original is None:  # NUMBA_DISABLE_JIT: a plain Python function
        return dispatcher

    def _compile_for_args(*args: Any, **kws: Any) -> Any:
        compile_once(dispatcher, *args)
        return original(*args, **kws)

    dispatcher._compile_for_args = _compile_for_args
    return dispatcher


def _lock_path(dispatcher: Any, signature: tuple) -> str | None:
    """The lock file of one kernel and signature, in numba's cache folder for the
    kernel (``NUMBA_CACHE_DIR`` or beside its source), or None: not cached, no fcntl."""
    if fcntl is None:
        return None
    folder = getattr(getattr(dispatcher, "_cache", None), "_cache_path", None)
    if not folder:  # cache=False: numba's NullCache
        return None
    func = dispatcher.py_func
    name = f"{func.__module__}.{func.__qualname__}"
    key = hashlib.sha256(f"{name} {signature}".encode()).hexdigest()[:16]
    return os.path.join(folder, f"{func.__qualname__}-{key}.compile.lock")


@contextlib.contextmanager
def _locked(path: str) -> Iterator[None]:
    """An exclusive ``flock`` on ``path`` for the block, or none if the file cannot be
    opened (a cache folder that cannot be written: numba then warns and does not cache)
    or the lock is not free within :data:`WAIT_LIMIT`."""
    fd = None
    try:
        os.makedirs(os.path.dirname(path), exist_ok=True)
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o666)
    except OSError:
        pass
    try:
        if fd is not None:
            _acquire(fd)
        yield
    finally:
        if fd is not None:
            os.close(fd)  # releases the lock


def _acquire(fd: int) -> bool:
    """Take the lock on ``fd``, polling until :data:`WAIT_LIMIT`; False if not taken."""
    deadline = time.monotonic() + WAIT_LIMIT
    while True:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            return True
        except BlockingIOError:
            if time.monotonic() > deadline:
                return False
            time.sleep(POLL)
        except OSError:  # a file system without flock
            return False
