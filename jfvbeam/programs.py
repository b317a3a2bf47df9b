"""The library's large programs, kept on disk as lowered programs (``jax.export``) so that a
new process calling the same model skips tracing.

JAX's persistent compilation cache (:mod:`jfvbeam._config`) keys the compiled code by the
lowered program, so every new process still traces and lowers the model before it can read
the cache: for the windmill's time loop and consistent start that is 4-5 s of the 5 s a
cached first call took on the 2-core development machine.  :func:`jit` stores the lowered
program itself under a key of everything that decides it; a later process with the same
key reads it back (milliseconds) and compiles it, which the compilation cache turns into a
read (``benchmarks/probes/first_call_windmill.py``).

The key (SHA-256) covers: the library's source files, the versions of JAX and jaxlib and
the backend, the traced modules' switches (upper-case module constants of plain values),
JAX's numerics settings, every field of the model (arrays by content), the program's name
and static options, and the structure, shapes and dtypes of its arguments.  Parameter
values are arguments, never part of the key.  A program that cannot be exported (a host
callback) or a model field of an unknown type falls back to plain :func:`_config.jit`;
so does an unreadable file, which is then written anew.

A *tiered* program (``jit(..., tiered=True)``, the time loop) keeps, per signature, a
:class:`Tiers`: where :func:`_config.tiered`, an executable compiled at XLA's backend
optimisation level 0 first, and the optimised one, compiled in the background on request
(``simulate`` asks once the time run on the quick one reaches its compile time) and written
to the compilation cache with a marker beside the program's file, so that a new process
compiles (reads) the optimised one at once; elsewhere the optimised one alone.  The static
solves, linearisations and buckling matrices are tiered by their own calls
(``tiered="calls"``): their optimised code is compiled once the calls spent as long on the
quick code as its compilation took.  With
:mod:`jfvbeam._config`'s ISA cap both give the same bits.  Its ``prefetch(*args)`` (arrays
or ``jax.ShapeDtypeStruct`` leaves) traces and lowers it at once and compiles it in a
background thread (XLA releases the GIL): ``simulate`` prefetches a new time loop from the
shapes of its consistent start, then traces, compiles and runs the start while XLA compiles
the loop (``benchmarks/README.md``, "the loop compiled while the start runs").

New executables go into the compilation cache after the run that needed them
(:func:`deferred_cache_write`, :func:`writes_after`): JAX writes an entry before it returns
the executable, and serialising the windmill loop's quick code took 0.26-0.40 s of a user's
very first call.  A quick loop read from the cache counts the compilation it saved, so that a
short run in a later process asks for no optimised code (which that process would wait for
at its exit).

Stored in ``<cache dir>/programs`` (``JFVBEAM_CACHE_DIR``, default
``~/.cache/jfvbeam/jax``), a file of 0.1-1 MB per model and program; off, like the
compilation cache, with ``JFVBEAM_NO_CACHE=1``, or with :data:`ENABLED` set to ``False``.
Nothing is ever evicted: a changed library or model writes new files beside the old ones,
and the folder may be deleted at any time.  The files are trusted as the compilation
cache's are (they are unpickled): keep the folder private to the user.
"""

from __future__ import annotations

import contextlib
import dataclasses
import functools
import hashlib
import importlib
import os
import pathlib
import pickle
import threading
import time
import weakref

import jax
import numpy as np

from . import _config

ENABLED = True
_FORMAT = b"jfvbeam-program-1"
_library = None


def directory():
    """Where programs are kept, or ``None`` (disk programs off)."""
    root = _config.cache_dir()
    return None if root is None or not ENABLED else os.path.join(root, "programs")


def _library_digest():
    global _library
    if _library is None:
        h = hashlib.sha256(_FORMAT)
        root = pathlib.Path(__file__).parent
        for path in sorted(root.rglob("*.py")):
            h.update(str(path.relative_to(root)).encode() + b"\0" + path.read_bytes() + b"\0")
        import jaxlib

        h.update(f"{jax.__version__} {jaxlib.__version__} {jax.default_backend()}".encode())
        _library = h.hexdigest()
    return _library


def _plain(v):
    return v is None or isinstance(v, (bool, int, float, str)) or (
        isinstance(v, tuple) and all(_plain(x) for x in v))


# the modules whose code is traced into the programs (their switches enter the key; the
# examples, I/O and plotting modules only build models or read results)
_TRACED = ("_config", "airfoils", "assembly", "banded", "dense", "implicit", "integrators", "model", "newton",
           "rotations", "sections", "small", "state", "timefunctions")


def _switches():
    """The traced modules' switches as they are now (step_ab-style experiments change them),
    the same whichever modules the process has imported."""
    names = [f"jfvbeam.{m}" for m in _TRACED]
    for pkg in ("elements", "analyses"):
        folder = pathlib.Path(__file__).parent / pkg
        names += sorted(f"jfvbeam.{pkg}.{p.stem}" for p in folder.glob("*.py") if p.stem != "__init__")
    items = []
    for name in names:
        for k, v in sorted(vars(importlib.import_module(name)).items()):
            if k.isupper() and _plain(v):
                items.append((name, k, v))
    return repr(items)


def fingerprint(obj, h=None):
    """Feed ``obj`` (a model, options, a tuple of them) into the hash ``h``: dataclasses and
    named tuples by type and fields, arrays by dtype, shape and bytes, plain values by
    ``repr``.  Raises ``TypeError`` for anything else (no disk program then)."""
    h = hashlib.sha256() if h is None else h
    t = type(obj)
    if obj is None or isinstance(obj, (bool, int, float, str, np.generic)):
        h.update(f"{t.__name__}:{obj!r};".encode())
    elif isinstance(obj, np.ndarray):
        h.update(f"nd:{obj.dtype.str}:{obj.shape};".encode())
        h.update(np.ascontiguousarray(obj).tobytes())
    elif dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        h.update(f"dc:{t.__module__}.{t.__qualname__}(".encode())
        for f in dataclasses.fields(obj):
            if not f.name.startswith("_"):
                h.update(f.name.encode() + b"=")
                fingerprint(getattr(obj, f.name), h)
        h.update(b")")
    elif isinstance(obj, tuple) and hasattr(t, "_fields"):
        h.update(f"nt:{t.__module__}.{t.__qualname__}(".encode())
        for name, v in zip(t._fields, obj):
            h.update(name.encode() + b"=")
            fingerprint(v, h)
        h.update(b")")
    elif isinstance(obj, (tuple, list)):
        h.update(f"{t.__name__}[{len(obj)}](".encode())
        for v in obj:
            fingerprint(v, h)
        h.update(b")")
    elif isinstance(obj, dict):
        h.update(f"dict[{len(obj)}](".encode())
        for k in sorted(obj, key=repr):
            fingerprint(k, h)
            fingerprint(obj[k], h)
        h.update(b")")
    else:
        raise TypeError(f"no fingerprint for {t.__qualname__}")
    return h


def _key(model, name, leaves, treedef):
    h = hashlib.sha256(_library_digest().encode())
    h.update(_switches().encode())
    h.update(repr((jax.config.jax_enable_x64, jax.config.jax_default_matmul_precision,
                   jax.config.jax_numpy_dtype_promotion)).encode())
    fingerprint(model, h)
    fingerprint(name, h)
    h.update(str(treedef).encode())
    h.update(repr([str(jax.typeof(x)) for x in leaves]).encode())
    return h.hexdigest()


def _read(path):
    from jax import export

    with open(path, "rb") as f:
        blob = f.read()
    if not blob.startswith(_FORMAT):
        raise ValueError("not a jfvbeam program")
    out_tree, body = pickle.loads(blob[len(_FORMAT):])
    return export.deserialize(bytearray(body)), out_tree


def _write(path, exported, out_tree):
    os.makedirs(os.path.dirname(path), exist_ok=True)
    tmp = f"{path}.{os.getpid()}.tmp"
    with open(tmp, "wb") as f:
        f.write(_FORMAT + pickle.dumps((out_tree, bytes(exported.serialize()))))
    os.replace(tmp, path)  # atomic: a concurrent reader sees the old file or the new one


def _exported(model, name, fn, leaves, treedef, once):
    """The program of ``fn`` at the arguments' structure, from disk or traced, exported and
    stored, as a function of the argument leaves; ``None`` where that is not possible."""
    folder = directory()
    if folder is None:
        return None
    try:
        path = os.path.join(folder, _key(model, name, leaves, treedef) + ".jfx")
    except TypeError:
        return None
    try:
        exported, out_tree = _read(path)
    except Exception:  # absent, unreadable or of another format: trace it anew
        from jax import export

        out = []

        def flat(*lv):
            res = jax.tree_util.tree_flatten(fn(*jax.tree_util.tree_unflatten(treedef, lv)))
            out.append(res[1])
            return res[0]

        try:
            exported = export.export(jax.jit(flat))(*leaves)
        except Exception:  # host callbacks, or an error that plain jit will report
            return None
        out_tree = out[0]
        try:
            _write(path, exported, out_tree)
        except Exception:  # a read-only or full disk must not break the run
            pass
    compiled = _config.jit(exported.call, once=once)

    def run(leaves):
        return jax.tree_util.tree_unflatten(out_tree, compiled(*leaves))

    run._cache_size = compiled._cache_size
    run.lower = lambda leaves: jax.jit(exported.call).lower(*leaves)  # options given at compile
    run.invoke = lambda exe, args: jax.tree_util.tree_unflatten(out_tree, exe(*jax.tree_util.tree_leaves(args)))
    run.marker = path + ".optimized"  # written once the optimised executable was compiled
    return run


_compilers = {}
_deferring = threading.local()


def _install_deferral():
    """Let :func:`deferred_cache_write` catch this thread's writes to JAX's compilation
    cache (JAX calls ``compilation_cache.put_executable_and_time`` by module attribute after
    every compilation it keeps).  Private JAX API: where it is missing, writes stay as JAX
    does them.  Installed once, on import."""
    try:
        from jax._src import compilation_cache
    except ImportError:
        return
    put = getattr(compilation_cache, "put_executable_and_time", None)
    if put is None or getattr(put, "_jfvbeam", False):
        return

    def put_or_defer(*args, **kwargs):
        pending = getattr(_deferring, "writes", None)
        if pending is None:
            return put(*args, **kwargs)
        pending.append(functools.partial(put, *args, **kwargs))

    put_or_defer._jfvbeam = True
    compilation_cache.put_executable_and_time = put_or_defer


_pending, _held = [], [0]
_pending_lock = threading.Lock()


@contextlib.contextmanager
def deferred_cache_write():
    """This thread's compilation-cache writes inside the block taken out of the compilation:
    made at the end of the block, or after the outermost :func:`writes_after` block in
    progress, in the library's cache-write thread.  Writing the windmill loop's quick
    executable (serialising and compressing it) takes 0.26-0.40 s, which a user's very first
    ``simulate`` call used to wait for before its run could start (``benchmarks/README.md``,
    "The first cached process").  The interpreter waits for the writes at exit
    (``concurrent.futures`` joins its threads), so the next process finds them."""
    outer = getattr(_deferring, "writes", None)
    _deferring.writes = writes = []
    try:
        yield
    finally:
        _deferring.writes = outer
        with _pending_lock:
            _pending.extend(writes)
        _flush()


@contextlib.contextmanager
def writes_after():
    """Hold the cache writes of :func:`deferred_cache_write` until the block ends (nests):
    ``simulate`` holds them while it runs, so that serialising an executable does not take
    CPU time from the run."""
    with _pending_lock:
        _held[0] += 1
    try:
        yield
    finally:
        with _pending_lock:
            _held[0] -= 1
        _flush()


def _flush():
    """The pending writes to the cache-write thread, unless a :func:`writes_after` holds them."""
    with _pending_lock:
        if _held[0]:
            return
        writes = _pending[:]
        del _pending[:]
    for write in writes:
        _background(write, "cache")


def _note_saved(event, seconds, **kwargs):
    """JAX's report of a compilation-cache read: the compile seconds it saved, for
    :meth:`Tiers._compile_quick` (in the compiling thread)."""
    saved = getattr(_deferring, "saved", None)
    if saved is not None and event == "/jax/compilation_cache/compile_time_saved_sec":
        saved.append(max(0.0, float(seconds)))


_install_deferral()
jax.monitoring.register_event_duration_secs_listener(_note_saved)


def _background(fn, lane="compile"):
    """``fn()`` run in one of the library's compile threads (XLA releases the GIL while it
    compiles), one thread per ``lane``: a ``concurrent.futures.Future``.  The optimised
    executables of :class:`Tiers` have a lane of their own, so that a program needed now
    never waits behind one."""
    if lane not in _compilers:
        from concurrent.futures import ThreadPoolExecutor

        _compilers[lane] = ThreadPoolExecutor(max_workers=1, thread_name_prefix=f"jfvbeam-{lane}")
    return _compilers[lane].submit(fn)


class Tiers:
    """One argument signature of a tiered program (:func:`jit` with ``tiered=True``): a
    quick executable, compiled first at XLA's backend optimisation level 0 (``quick_first``),
    and the optimised one, compiled in the background on :meth:`upgrade` (at once without
    ``quick_first``) and used once it is ready.
    With :func:`_config.tiered` their results are bit for bit the same, so a caller may
    switch between them at any point (``simulate`` does, between segments of a run).

    Where a program's optimised executable was compiled once (a marker beside its disk
    program), a new process compiles that one at once: the compilation cache reads it.
    ``quick_compile_s``: the quick compilation's seconds (read from the cache: the seconds
    that compilation took, whole); ``quick_run_s``: seconds the
    caller spent running the quick executable (``simulate`` adds them up)."""

    def __init__(self, lowered, invoke, marker, quick_first=True):
        _live.add(self)
        self._lowered, self._invoke, self._marker = lowered, invoke, marker
        self.quick_compile_s, self.quick_run_s = None, 0.0
        self.quick = self.optimized = None
        if quick_first and not (marker is not None and os.path.exists(marker)):
            self.quick = _background(self._compile_quick)
        else:  # needed now: not behind the optimised executables of other programs
            self.optimized = _background(self._compile_optimized)

    def _compile_quick(self):
        t = time.perf_counter()
        _deferring.saved = saved = []
        try:
            with deferred_cache_write():  # the run starts before the cache entry is written
                exe = self._lowered.compile(compiler_options=_config.options(quick=True))
        finally:
            _deferring.saved = None
        # read from the compilation cache: the compilation it saved counts (whole seconds,
        # as JAX keeps them), so that a short run does not ask for the optimised code that
        # its process would wait for at exit
        self.quick_compile_s = time.perf_counter() - t + sum(saved)
        return exe

    def _compile_optimized(self):
        exe = self._lowered.compile(compiler_options=_config.options())
        if self.quick is None or self.quick.done():
            self._lowered = None  # no compilation of it is left
        if self._marker is not None:
            try:
                pathlib.Path(self._marker).touch()
            except OSError:
                pass
        return exe

    def upgrade(self):
        """Compile the optimised executable in the background (once)."""
        if self.optimized is None:
            self.optimized = _background(self._compile_optimized, "optimise")

    def optimized_ready(self):
        """Whether calls now run the optimised executable."""
        return self.optimized is not None and (self.quick is None or self.optimized.done())

    def __call__(self, *args):
        """The optimised executable if ready, else the quick one (waiting for it)."""
        return self._invoke((self.optimized if self.optimized_ready() else self.quick).result(), args)


_live = weakref.WeakSet()


def optimise():
    """Compile the optimised executable of every tiered program in memory that runs its
    quick one, and wait for them: later calls run the optimised code (for timing runs, or
    before a long computation)."""
    for t in list(_live):
        t.upgrade()
    for t in list(_live):
        t.optimized.result()


# A self-timed tiered program (``jit(..., tiered="calls")``) asks for its optimised
# executable once the seconds its calls spent on the quick one reach this many times the
# quick compilation's
UPGRADE_AFTER = 1.0


def jit(model, name, fn, once=False, tiered=False, disk=True):
    """``fn`` (a pure function of arrays, closing over ``model`` and the static options in
    ``name``) compiled like :func:`_config.jit` (``once`` as there), its lowered program
    kept on disk under the key described in the module docstring.  ``name`` must name
    everything static that ``fn`` closes over besides ``model``.

    ``tiered``: each signature is a :class:`Tiers` (a quick executable first where
    :func:`_config.tiered`), returned by the program's ``tiers(*args)``, which its
    ``prefetch(*args)`` creates; calls run its best executable ready.  ``tiered="calls"``:
    the program times its own calls on the quick executable and upgrades after
    :data:`UPGRADE_AFTER` times its compilation (the static solves and linearisations: one
    call, or a few, rarely pay for the optimised compile; a design loop's many do).
    ``disk=False``: never on disk (a program with a host callback, which cannot be
    exported)."""
    plain = _config.jit(fn, once=once)
    programs, tier, called = {}, {}, set()
    quick_first = tiered and _config.tiered()

    def signature(args):
        leaves, treedef = jax.tree_util.tree_flatten(args)
        return leaves, treedef, (treedef, tuple(str(jax.typeof(x)) for x in leaves))

    def program(leaves, treedef, sig):
        if directory() is None or not disk:
            return None
        if sig not in programs:
            programs[sig] = _exported(model, name, fn, leaves, treedef, once)
        return programs[sig]

    def tiers(*args):
        """The :class:`Tiers` of ``args``' signature (arrays or ``jax.ShapeDtypeStruct``
        leaves): traced and lowered now, compiled in the background, on first use."""
        leaves, treedef, sig = signature(args)
        if sig not in tier:
            with _config.gc_paused():
                run = program(leaves, treedef, sig)
                if run is None:
                    tier[sig] = Tiers(jax.jit(fn).lower(*args), lambda exe, a: exe(*a), None, quick_first)
                else:
                    tier[sig] = Tiers(run.lower(leaves), run.invoke, run.marker, quick_first)
        return tier[sig]

    def timed(t, args):
        """A self-timed program's call: its seconds on the quick executable add up."""
        if t.optimized_ready():
            return t(*args)
        t.quick.result()  # compiled (not timed)
        start = time.perf_counter()
        out = jax.block_until_ready(t(*args))
        t.quick_run_s += time.perf_counter() - start
        if t.quick_run_s >= UPGRADE_AFTER * (t.quick_compile_s or 0.0):
            t.upgrade()
        return out

    def call(*args):
        if tiered is True:
            return tiers(*args)(*args)
        if tiered == "calls":
            return timed(tiers(*args), args)
        with _config.gc_paused():  # a first call traces
            leaves, treedef, sig = signature(args)
            run = program(leaves, treedef, sig)
            first = sig not in called  # compiles: its cache write deferred
            called.add(sig)
            with deferred_cache_write() if first else contextlib.nullcontext():
                return plain(*args) if run is None else run(leaves)

    call.lower = plain.lower  # the traced program, as jax.jit's (probes, tests)
    if tiered:
        call.tiers = call.prefetch = tiers
    # compiled programs, as jax.jit's (tests count compilations)
    call._cache_size = lambda: plain._cache_size() + len(tier) + sum(
        f._cache_size() for f in programs.values() if f is not None)
    return call
