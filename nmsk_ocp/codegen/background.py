"""Finish a cache entry in a detached process: compile generated C, write the manifest, and
rename the build folder into place (the entry appears whole or not at all).

Run by path: ``python background.py SPEC.json`` (the package is found through the spec's
``package_root``). When the build folder holds saved
Functions (``generate.json``), their C is generated here first, by
:func:`nmsk_ocp.codegen.fastcore.generate_saved`, so the process that asked for the
library never waits for code generation either. The spec names the compiler, the flags and
recipe, the sources in the build folder, the library name, the entry's folder and the
manifest's fields. :func:`nmsk_ocp.codegen.toolchain.cached_build` writes the spec and
starts this script when the compile policy is ``background``. It runs at the lowest
scheduling priority, so it takes only the CPU that the work in front of it leaves idle.
When it is done it takes the compiles asked for meanwhile from the cache's queue
(``.queue/``, written by ``_start_background`` while this one ran), one after another.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import uuid


def finish(spec: dict) -> int:
    """Compile and install the entry ``spec`` describes; returns 0 when the entry is in place."""
    tmp, entry, lib = spec["tmp"], spec["entry"], spec["library"]
    sys.path.insert(0, spec["package_root"])
    from nmsk_ocp.codegen.toolchain import sha256_file
    try:
        sources = spec["sources"]
        if os.path.exists(os.path.join(tmp, "generate.json")):
            from nmsk_ocp.codegen.fastcore import generate_saved
            sources = generate_saved(tmp)
        tail = ["-fPIC", "-shared", *sources, "-o", lib, "-lm"]
        for argv in ([*spec["compiler"], *spec["flags"], *spec["recipe"], *tail],
                     [*spec["compiler"], *spec["flags"], *tail]):
            if subprocess.run(argv, cwd=tmp, capture_output=True).returncode == 0:
                break
        else:
            return 1
        manifest = dict(spec["manifest"], library=lib, library_sha256=sha256_file(os.path.join(tmp, lib)))
        with open(os.path.join(tmp, "manifest.json"), "w", encoding="utf-8") as f:
            json.dump(manifest, f, indent=1)
        if os.path.exists(entry):
            trash = os.path.join(os.path.dirname(entry), f".trash-{uuid.uuid4().hex[:12]}")
            try:
                os.rename(entry, trash)
                shutil.rmtree(trash, ignore_errors=True)
            except OSError:
                pass
        try:
            os.rename(tmp, entry)
            tmp = None
        except OSError:
            pass                     # another process installed the entry first
        return 0
    finally:
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)
        try:
            os.remove(spec["pending"])
        except OSError:
            pass


def next_queued(queue: str):
    """Claim the oldest spec waiting in the queue folder (a rename, so two processes never take
    the same one); returns the spec, or None when the queue is empty."""
    try:
        names = sorted(n for n in os.listdir(queue) if n.endswith(".json"))
    except OSError:
        return None
    for name in names:
        claimed = os.path.join(queue, name[:-5] + f".claimed-{os.getpid()}")
        try:
            os.rename(os.path.join(queue, name), claimed)
        except OSError:
            continue                     # another process took it
        try:
            with open(claimed, encoding="utf-8") as fh:
                spec_path = fh.read().strip()
            with open(spec_path, encoding="utf-8") as fh:
                return json.load(fh)
        except (OSError, ValueError):
            continue                     # its build folder is gone: nothing to do
        finally:
            try:
                os.remove(claimed)
            except OSError:
                pass
    return None


def main(spec_path: str) -> int:
    """Compile the spec at ``spec_path``, then every spec queued meanwhile; 0 when all installed."""
    with open(spec_path, encoding="utf-8") as fh:
        return work_through(json.load(fh))


def drain(queue: str) -> int:
    """Compile every spec waiting in the queue folder ``queue`` (the compiles a parallel run held,
    ``toolchain.compiles_held``); 0 when all installed."""
    return work_through(next_queued(queue))


def work_through(spec) -> int:
    """Compile ``spec`` (or nothing, when None), then every spec waiting in its queue."""
    status = 0
    while spec is not None:
        status |= finish(spec)
        spec = next_queued(spec["queue"]) if spec.get("queue") else None
    return status


if __name__ == "__main__":
    # the lowest priority: a compile for the next run never slows the solves of this one (the
    # caller started it without setsid(), where nice counts: see toolchain.detached)
    try:
        os.nice(19)
    except (AttributeError, OSError):
        pass
    sys.exit(drain(sys.argv[2]) if sys.argv[1] == "--queue" else main(sys.argv[1]))
