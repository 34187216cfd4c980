"""A C source of the package built once into the cache with the C compiler and loaded with ``ctypes``
(layer 0: imports nothing of ours but ``caches``).

:func:`shared_library` compiles ``source`` with ``$CC`` (else the compiler Python was built with, else
``cc``/``gcc``/``clang``) and :data:`C_FLAGS` into ``caches.cache_dir(kind)``, keyed by the source's bytes,
the command and the platform, so an edit or another compiler builds again and nothing else does; a
failed build is remembered (the same source is not tried again on every run). Building takes a few
tenths of a CPU-second once; loading is a ``dlopen``. Each ``ctypes`` call releases the GIL.
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import platform
import shlex
import shutil
import subprocess
import sysconfig
import threading
from collections.abc import Callable
from pathlib import Path
from typing import Any

from impactlog.caches import cache_dir

C_FLAGS = ("-O2", "-fPIC", "-shared", "-ffp-contract=off", "-fno-fast-math")
"""Optimised, position independent, every value one rounded IEEE operation (no fused multiply-add)."""

_lock = threading.Lock()
_once_lock = threading.Lock()
_once: dict[str, Any] = {}


def c_kernels_wanted() -> bool:
    """False with ``IMPACTLOG_KERNELS=numba``: the analysis' C loops (pose loops, low-pass) are not used and
    their numba / NumPy loops run (for benchmarks and tests; the scanner has ``IMPACTLOG_SCANNER``)."""
    return os.environ.get("IMPACTLOG_KERNELS", "auto").strip().lower() != "numba"


def load_once(key: str, load: Callable[[], Any]) -> Any:
    """``load()``'s result, computed the first time ``key`` is asked for in this process (None included:
    a failed build is not retried)."""
    with _once_lock:
        if key not in _once:
            _once[key] = load()
        return _once[key]


def compiler() -> list[str] | None:
    """The C compiler command: ``$CC``, else the one Python was built with, else ``cc``/``gcc``/``clang``."""
    for cmd in (os.environ.get("CC"), sysconfig.get_config_var("CC")):
        if cmd:
            parts = shlex.split(cmd)
            if parts and shutil.which(parts[0]):
                return parts
    for name in ("cc", "gcc", "clang"):
        if shutil.which(name):
            return [name]
    return None


def shared_library(source: Path, kind: str, *, libs: tuple[str, ...] = ("-lm",)) -> ctypes.CDLL | None:
    """``source`` built (once, into ``cache_dir(kind)``) and loaded; None when no compiler works here."""
    try:
        src = source.read_bytes()
    except OSError:
        return None
    cc = compiler()
    if cc is None:
        return None
    cmd = [*cc, *C_FLAGS]
    key = hashlib.sha256(src + repr((cmd, libs, platform.machine(), platform.system())).encode()).hexdigest()[:16]
    where = cache_dir(kind)
    stem = f"{source.stem}-{key}"
    lib_path = where / f"{stem}.so"
    failed = where / f"{stem}.failed"
    with _lock:
        try:
            if not lib_path.exists():
                if failed.exists():
                    return None  # this compiler failed on this source before: not again every run
                where.mkdir(parents=True, exist_ok=True)
                tmp = where / f"{stem}.{os.getpid()}.{threading.get_ident()}.tmp"
                try:
                    run = subprocess.run(
                        [*cmd, "-o", str(tmp), str(source), *libs],
                        capture_output=True,
                        text=True,
                        timeout=300,
                        check=False,
                    )
                    if run.returncode != 0 or not tmp.exists():
                        failed.write_text(f"{shlex.join(cmd)}\n{run.stderr}")
                        return None
                    os.replace(tmp, lib_path)  # whole or not at all: two processes building at once both succeed
                finally:
                    tmp.unlink(missing_ok=True)
            return ctypes.CDLL(str(lib_path))
        except (OSError, subprocess.SubprocessError):
            return None
