"""The toolchain of generated code: the C compiler, the compile recipe and the cache of libraries.

Compiler: ``$CC`` if set (may carry flags, e.g. ``CC="gcc -m64"``), else the
first of ``cc``, ``gcc``, ``clang`` on the PATH; the command is
``CC -O2 -fPIC -shared source.c -o lib.so -lm`` (plus :data:`COMPILE_RECIPE`).
``$NMSK_NO_COMPILER`` (set, not "0") simulates a machine without one: callers
then fall back to CasADi's virtual machine after one notice (:func:`notice_vm`).

Cache: libraries live in ``~/.cache/nmsk_ocp/codegen`` (or ``$NMSK_CACHE_DIR``),
one folder per entry, keyed by :func:`content_hash` (the serialized Functions,
the options, the recipe and the CasADi version). :func:`cached_build` uses an
entry only when its manifest, key and library checksum match and it loads;
otherwise it rebuilds it in a private folder renamed into place, so processes
sharing the cache never see half an entry.

Example
-------
>>> import casadi as ca
>>> x = ca.SX.sym("x")
>>> f = ca.Function("f", [x], [x ** 2])
>>> content_hash([f], {"flags": ["-O1"]}) == content_hash([f], {"flags": ["-O1"]})
True
>>> same_signature(f, rename_function(f, "g"))
True
"""

from __future__ import annotations

import hashlib
import json
import os
import shlex
import shutil
import subprocess
import sys
import tempfile
import time
import uuid
from contextlib import contextmanager
from pathlib import Path

import casadi as ca

from nmsk_ocp.base.errors import DataError

from ..config import nearest_hint

__all__ = ["CACHE_ENV", "CACHE_FORMAT", "CASADI_VERSION", "COMPILE_RECIPE", "DEFAULT_CACHE_DIR", "DEFAULT_FLAGS",
           "NO_COMPILER_ENV", "CompileError", "cache_dir", "cached_build", "compile_options", "compile_shared",
           "compiler_or_vm", "content_hash", "find_compiler", "notice_vm", "read_manifest", "rename_function",
           "run_compiler", "same_signature", "sha256_file"]

CASADI_VERSION = ca.CasadiMeta.version()
#: Environment variable naming the cache folder of compiled libraries.
CACHE_ENV = "NMSK_CACHE_DIR"
#: Environment variable that, set to anything but "" or "0", disables the C compiler.
NO_COMPILER_ENV = "NMSK_NO_COMPILER"
DEFAULT_CACHE_DIR = Path("~/.cache/nmsk_ocp/codegen")
DEFAULT_FLAGS = ("-O2",)

#: Format tag of cache entries and export manifests (part of every content hash).
CACHE_FORMAT = "nmsk_ocp.codegen/1"
_COMPILE_OPTIONS = ("flags", "derivatives", "cache_dir")
_notice_shown = False


class CompileError(RuntimeError):
    """The C compiler rejected generated code; the message ends with its output."""



def find_compiler() -> list[str] | None:
    """The C compiler command as an argv list, or None when there is none.

    ``$NMSK_NO_COMPILER`` (set, not "0") simulates a machine without one.

    Examples
    --------
    >>> find_compiler()                  # doctest: +SKIP
    ['/usr/bin/cc']
    """
    if os.environ.get(NO_COMPILER_ENV, "") not in ("", "0"):
        return None
    cc = os.environ.get("CC", "").strip()
    if cc:
        argv = shlex.split(cc)
        path = shutil.which(argv[0])
        return [path, *argv[1:]] if path else None
    for name in ("cc", "gcc", "clang"):
        path = shutil.which(name)
        if path:
            return [path]
    return None


def notice_vm() -> None:
    """Say once per process that generated code is not compiled and the virtual machine is used."""
    global _notice_shown
    if not _notice_shown:
        _notice_shown = True
        why = f"{NO_COMPILER_ENV} is set" if os.environ.get(NO_COMPILER_ENV, "") not in ("", "0") \
            else "no C compiler found (set CC or install cc)"
        print(f"nmsk_ocp: {why}; generated code is not compiled, CasADi's virtual machine is used (slower)",
              file=sys.stderr)


def compiler_or_vm() -> list[str] | None:
    """The C compiler command (:func:`find_compiler`), or None after the once-per-process
    notice that CasADi's virtual machine is used instead (:func:`notice_vm`).

    Examples
    --------
    >>> compiler = compiler_or_vm()
    >>> compiler is None or isinstance(compiler, list)
    True
    """
    compiler = find_compiler()
    if compiler is None:
        notice_vm()
    return compiler


def run_compiler(argv: list[str], cwd: Path) -> None:
    """Run one compiler command; raise :class:`CompileError` with its output on failure."""
    proc = subprocess.run(argv, cwd=cwd, capture_output=True, text=True)
    if proc.returncode != 0:
        tail = (proc.stderr or proc.stdout).strip().splitlines()[-20:]
        raise CompileError(f"C compiler failed ({' '.join(argv)}):\n" + "\n".join(tail))


#: Added to every shared-library build. Hidden visibility exports only the API
#: (CASADI_SYMBOL_EXPORT): CasADi's helpers (casadi_sq, casadi_fmax, ...) bind locally and are
#: inlined instead of called through the PLT, and loaded libraries cannot interpose each other's
#: helpers. -fno-math-errno lets sqrt compile to one instruction (generated code never reads
#: errno). Together about 15% faster, with bit-identical results.
COMPILE_RECIPE = ("-fno-math-errno", "-fvisibility=hidden", "-DGCC_HASCLASSVISIBILITY")


def compile_shared(compiler, sources, library, flags, cwd) -> None:
    """Compile ``sources`` into the shared library ``library`` in ``cwd`` (with :data:`COMPILE_RECIPE`,
    or without it for a compiler that refuses those options)."""
    tail = ["-fPIC", "-shared", *[str(src) for src in sources], "-o", str(library), "-lm"]
    try:
        run_compiler([*compiler, *flags, *COMPILE_RECIPE, *tail], Path(cwd))
    except CompileError:
        run_compiler([*compiler, *flags, *tail], Path(cwd))     # a compiler without these options


def cache_dir() -> Path:
    """The folder of cached libraries: ``$NMSK_CACHE_DIR`` or ``~/.cache/nmsk_ocp/codegen``."""
    return Path(os.environ.get(CACHE_ENV) or DEFAULT_CACHE_DIR).expanduser()



def sha256_file(path) -> str:
    """SHA-256 (hex) of a file's bytes."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def content_hash(functions, options: dict) -> str:
    """SHA-256 of the serialized ``functions``, the JSON of ``options`` and the CasADi version.

    Function-valued options are serialized too. This is the cache key and the
    export manifest's ``hash``.
    """
    h = hashlib.sha256()
    # the compile recipe is part of the key: a library built another way is another entry
    h.update(f"{CACHE_FORMAT}|casadi {CASADI_VERSION}|{' '.join(COMPILE_RECIPE)}|".encode())
    plain = {k: v for k, v in sorted(options.items()) if not isinstance(v, ca.Function)}
    h.update(json.dumps(plain, sort_keys=True, default=str).encode())
    for k, v in sorted(options.items()):
        if isinstance(v, ca.Function):
            h.update(f"|{k}=".encode() + v.serialize().encode())
    for f in functions:
        h.update(b"|" + f.serialize().encode())
    return h.hexdigest()


def compile_options(options) -> tuple[tuple, int, Path]:
    """(flags, derivatives, cache root) of a :func:`~nmsk_ocp.codegen.compiled` options mapping, checked."""
    options = dict(options or {})
    for k in options:
        if k not in _COMPILE_OPTIONS:
            raise DataError(f"unknown compile option '{k}'{nearest_hint(k, _COMPILE_OPTIONS)}")
    flags = tuple(options.get("flags", DEFAULT_FLAGS))
    derivatives = int(options.get("derivatives", 0))
    if derivatives not in (0, 1, 2):
        raise DataError(f"compile option 'derivatives' must be 0, 1 or 2, got {derivatives}")
    root = Path(options["cache_dir"]).expanduser() if options.get("cache_dir") else cache_dir()
    return flags, derivatives, root


def read_manifest(entry: Path) -> dict | None:
    """The ``manifest.json`` of a cache entry or export folder, or None when missing or unreadable."""
    try:
        with open(entry / "manifest.json", encoding="utf-8") as f:
            m = json.load(f)
        return m if isinstance(m, dict) else None
    except (OSError, ValueError):
        return None


#: ``wait`` (compile now and use the library) or ``background`` (use the virtual machine now and
#: compile in a detached process for the next run); callers that opt in read it.
COMPILE_ENV = "NMSK_COMPILE"
COMPILE_POLICIES = ("background", "wait")
#: A pending background compile older than this [s] is taken to have died and is started again.
PENDING_TIMEOUT_S = 900.0


def compile_policy() -> str:
    """``$NMSK_COMPILE`` (``background`` by default, or ``wait``), checked.

    Example
    -------
    >>> os.environ["NMSK_COMPILE"] = "wait"; compile_policy()
    'wait'
    """
    value = os.environ.get(COMPILE_ENV, "background").strip().lower() or "background"
    if value not in COMPILE_POLICIES:
        raise DataError(f"${COMPILE_ENV} = {value!r}; allowed: {', '.join(COMPILE_POLICIES)}")
    return value


def load_entry(entry: Path, key: str, load, check=lambda obj: True):
    """The object of a complete, undamaged cache entry for ``key``, or None."""
    manifest = read_manifest(entry)
    if not (manifest and manifest.get("key") == key and manifest.get("format") == CACHE_FORMAT):
        return None
    lib = entry / str(manifest.get("library", ""))
    if not (lib.is_file() and sha256_file(lib) == manifest.get("library_sha256")):
        return None
    try:
        obj = load(lib)
    except Exception:       # a library that does not load is rebuilt
        return None
    return obj if obj is not None and check(obj) else None


def _other_compile_running(root: Path, mine: Path) -> bool:
    now = time.time()
    for p in root.glob(".pending-*"):
        try:
            if p != mine and now - p.stat().st_mtime < PENDING_TIMEOUT_S:
                return True
        except OSError:
            continue
    return False


#: Compiles asked for while another runs wait here (one spec file each) for that one to finish.
QUEUE_DIR = ".queue"


def detached() -> dict:
    """``subprocess.Popen`` options for a compile that outlives its caller and Ctrl-C: a process
    group of its own, without ``setsid()``. Linux's autogroup scheduler shares the CPU between
    ``setsid()`` groups as equals, whatever their nice values: after a ``setsid()`` a compile at
    nice 19 took a full core of two from the solves (measured: a busy loop's share 1.00 there,
    0.03 without it)."""
    if os.name != "posix":
        return {"creationflags": getattr(subprocess, "CREATE_NEW_PROCESS_GROUP", 0)}
    if sys.version_info >= (3, 11):
        return {"process_group": 0}
    return {"preexec_fn": os.setpgrp}


#: While True (inside :func:`compiles_held`, and in processes forked there), background compiles
#: are queued and none is started.
_HOLD = False


@contextmanager
def compiles_held(root: Path | None = None):
    """Hold the background compiles asked for inside (in this process and in worker processes
    forked inside): their specs wait in the cache's queue, and on leaving one background process
    starts and works through them. For parallel runs that keep every core busy: a compile beside
    them runs on a core they need, and on this kind of machine slows them even at nice 19 (they
    share the caches; measured 40 % on a solve). The compiles are for the next run, so holding
    them costs this run nothing.

    Example
    -------
    >>> with compiles_held():                        # doctest: +SKIP
    ...     pool.map(...)                            # compiles asked for here wait in .queue/
    """
    global _HOLD
    before = _HOLD
    _HOLD = True
    try:
        yield
    finally:
        _HOLD = before
        if not before:
            start_queued(root or cache_dir())


def start_queued(root: Path) -> bool:
    """Start one background process that works through the compiles waiting in ``root``'s queue
    (:func:`compiles_held`); returns whether there were any."""
    queue = root / QUEUE_DIR
    try:
        waiting = any(n.endswith(".json") for n in os.listdir(queue))
    except OSError:
        return False
    if waiting:
        script = Path(__file__).with_name("background.py")
        subprocess.Popen([sys.executable, str(script), "--queue", str(queue)], cwd=str(root),
                         stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                         **detached())
    return waiting


def _queue_ticket(root: Path, label: str, key: str, spec_path: Path) -> Path:
    """Put the build spec at ``spec_path`` in the cache's queue (oldest first); returns the ticket."""
    queue = root / QUEUE_DIR
    queue.mkdir(exist_ok=True)
    ticket = queue / f"{time.time():.6f}-{label}-{key[:24]}.json"
    ticket.write_text(str(spec_path), encoding="utf-8")
    return ticket


def _start_background(root: Path, label: str, key: str, entry: Path, compiler, flags, background, spawn=True):
    """Generate sources now, compile them in a detached process; returns the fallback object.

    One compile runs at a time per cache: while one runs, the spec of another goes into the
    queue (:data:`QUEUE_DIR`), which the running process works through before it exits.
    """
    pending = root / f".pending-{label}-{key[:24]}"
    root.mkdir(parents=True, exist_ok=True)
    try:
        fresh = pending.exists() and (time.time() - pending.stat().st_mtime) < PENDING_TIMEOUT_S
    except OSError:
        fresh = False
    if fresh or not spawn:
        # another process compiles (or has queued) this entry already, or the caller only wants
        # the fallback now (it decides later whether compiling pays)
        return background(None)[1]
    tmp = Path(tempfile.mkdtemp(prefix=f".build-{label}-", dir=root))
    sources, fallback = background(tmp)
    spec = {"tmp": str(tmp), "entry": str(entry), "library": f"lib{label}-{uuid.uuid4().hex[:12]}.so",
            "sources": [str(s) for s in sources or ()], "package_root": str(Path(__file__).resolve().parents[2]),
            "compiler": list(compiler), "flags": list(flags),
            "recipe": list(COMPILE_RECIPE), "pending": str(pending), "queue": str(root / QUEUE_DIR),
            "manifest": {"format": CACHE_FORMAT, "key": key, "casadi_version": CASADI_VERSION, "label": label}}
    spec_path = tmp / "build.json"
    spec_path.write_text(json.dumps(spec), encoding="utf-8")
    pending.write_text(str(os.getpid()), encoding="utf-8")
    if _HOLD:
        _queue_ticket(root, label, key, spec_path)
        return fallback              # compiles_held starts the queue's compile on leaving
    if _other_compile_running(root, pending):
        ticket = _queue_ticket(root, label, key, spec_path)
        if _other_compile_running(root, pending):
            return fallback          # the running compile takes it from the queue when it is done
        # it finished meanwhile, perhaps without seeing the queue: take the ticket back and compile
        # here, unless a compile took it in between
        try:
            ticket.unlink()
        except OSError:
            return fallback
    script = Path(__file__).with_name("background.py")
    subprocess.Popen([sys.executable, str(script), str(spec_path)], cwd=str(tmp), stdin=subprocess.DEVNULL,
                     stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, **detached())
    return fallback


def cached_build(root: Path, label: str, key: str, build, load, check=lambda obj: True, background=None,
                 compiler=None, flags=(), spawn=True):
    """Load the cache entry ``label-key`` or (re)build it; a damaged entry is never used.

    ``build(folder, libname)`` writes sources into ``folder`` and compiles them
    into ``libname``, which it returns; ``load(path)`` turns a library into a
    Function; ``check(obj)`` compares the loaded object with what was asked for.
    Builds happen in a private folder that is renamed into place, so a
    concurrent process never sees half an entry.

    With ``background`` (a function ``folder -> (sources, fallback)`` that writes the
    sources, or saved Functions to generate them from, into the folder; called with
    None it only returns ``(None, fallback)``) and the ``background`` compile policy, a
    missing entry is not waited for: a detached process generates and compiles, and
    the fallback (the virtual machine's Function) is returned now; the next run finds
    the library in the cache. With ``spawn=False`` nothing is started (the caller
    asks again with ``spawn=True`` once it knows compiling pays); at most one
    background compile runs at a time per cache, the others wait in its queue.
    """
    entry = root / f"{label}-{key[:24]}"
    obj = load_entry(entry, key, load, check)
    if obj is not None:
        return obj
    if background is not None and compile_policy() == "background":
        return _start_background(root, label, key, entry, compiler, flags, background, spawn)
    root.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".build-{label}-", dir=root))
    try:
        # a fresh file name per build: the dynamic loader would hand back an
        # already-loaded library of the same path, even one since replaced on disk
        libname = build(tmp, f"lib{label}-{uuid.uuid4().hex[:12]}.so")
        manifest = {"format": CACHE_FORMAT, "key": key, "casadi_version": CASADI_VERSION, "label": label,
                    "library": libname, "library_sha256": sha256_file(tmp / libname)}
        (tmp / "manifest.json").write_text(json.dumps(manifest, indent=1), encoding="utf-8")
        if entry.exists():
            trash = root / f".trash-{uuid.uuid4().hex[:12]}"
            try:
                entry.rename(trash)
                shutil.rmtree(trash, ignore_errors=True)
            except OSError:
                pass
        try:
            tmp.rename(entry)
            path = entry / libname
        except OSError:             # another process installed the entry first: use our own build
            path = tmp / libname
            tmp = None
    finally:
        if tmp is not None and tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)
    obj = load(path)
    if not check(obj):
        raise CompileError(f"the freshly built library {path} does not match the Function it was built from")
    return obj


def same_signature(a: ca.Function, b: ca.Function) -> bool:
    """Whether two Functions have the same numbers of inputs and outputs and the same sparsities."""
    return (a.n_in() == b.n_in() and a.n_out() == b.n_out()
            and all(a.sparsity_in(i) == b.sparsity_in(i) for i in range(a.n_in()))
            and all(a.sparsity_out(i) == b.sparsity_out(i) for i in range(a.n_out())))



def rename_function(fn: ca.Function, name: str) -> ca.Function:
    """``fn`` under another name: an inlined copy for SX (the same operations), a call for MX."""
    sym = fn.sx_in() if fn.is_a("SXFunction") else fn.mx_in()
    return ca.Function(name, sym, fn.call(sym), fn.name_in(), fn.name_out(), {"allow_duplicate_io_names": True})

