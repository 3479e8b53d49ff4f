"""Taichi runtime management: ``nnsample.init`` / ``nnsample.reset``; nothing runs at import.

* ``init(arch=None)`` uses the CPU unless the environment names an arch (``NNSAMPLE_ARCH``, then
  ``TI_ARCH``); an explicit ``arch=`` always wins.  Taichi itself lets ``TI_ARCH`` override the
  ``arch`` argument of ``ti.init``; we remove it from the environment for the duration of the call
  so the caller's choice is what runs, and report which arch is in use and why.
* ``arch="cuda"`` on a machine without a usable CUDA device raises :class:`BackendUnavailable`
  (Taichi's ``enable_fallback`` is off: no silent CPU run).
* Taichi's ``fast_math`` is off: float32 arithmetic is IEEE, so a kernel's results are fixed by
  its operations as written and do not depend on the CPU LLVM compiles for (under fast math the
  committed runs replayed on one AMD EPYC and not on another; docs/reproducibility.md).  Its
  ``advanced_optimization`` passes are off too: they change no float then, and cost most of
  the compile time.  ``TI_FAST_MATH``/``TI_ADVANCED_OPTIMIZATION`` in the environment are
  overridden (Taichi warns), except under ``NNSAMPLE_TAICHI_OPTIONS=1`` (``bench compile``).
"""

from __future__ import annotations

import contextlib
import json
import os
import platform
from dataclasses import dataclass

_ARCHES = ("cpu", "cuda")
#: Taichi's compile options as nnsample sets them (module docstring)
TAICHI_OPTIONS = {"fast_math": False, "advanced_optimization": False}


class BackendUnavailable(RuntimeError):
    """The requested Taichi backend cannot be used on this machine."""


@dataclass(frozen=True)
class RuntimeInfo:
    arch: str
    threads: int | None
    source: str  # "argument", "NNSAMPLE_ARCH", "TI_ARCH" or "default"
    device: str
    generation: int


_state: dict = {"info": None, "generation": 0}


def _device_name(arch: str) -> str:
    if arch == "cuda":
        try:
            import subprocess

            out = subprocess.run(
                ["nvidia-smi", "--query-gpu=name", "--format=csv,noheader"],
                capture_output=True, text=True, timeout=10, check=False,
            )
            name = out.stdout.strip().splitlines()
            return name[0] if name else "cuda device"
        except (OSError, subprocess.SubprocessError):
            return "cuda device"
    return f"{cpu_model()} ({os.cpu_count()} cores)"


def cpu_model() -> str:
    """This machine's CPU model (``/proc/cpuinfo``; the platform's name for it elsewhere)."""
    cpu = platform.processor() or platform.machine()
    with contextlib.suppress(OSError):
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    return cpu


def init(arch: str | None = None, threads: int | None = None, debug: bool = False,
         quiet: bool = True) -> RuntimeInfo:
    """Initialise Taichi for nnsample; returns which arch is in use (and why)."""
    import taichi as ti

    source = "argument"
    if arch is None:
        for var in ("NNSAMPLE_ARCH", "TI_ARCH"):
            if os.environ.get(var):
                arch, source = os.environ[var].strip().lower(), var
                break
        else:
            arch, source = "cpu", "default"
    if arch in ("x64", "arm64"):
        arch = "cpu"
    if arch not in _ARCHES:
        raise ValueError(f"arch must be one of {_ARCHES} (or None), got {arch!r} (from {source})")
    if threads is not None:
        if isinstance(threads, bool) or not isinstance(threads, int) or threads <= 0:
            raise ValueError(f"threads must be a positive integer, got {threads!r}")
        if arch != "cpu":
            raise ValueError(f"threads applies to the CPU backend only, got threads={threads!r} "
                             f"with arch={arch!r}")
    options = dict(TAICHI_OPTIONS)
    if os.environ.get("NNSAMPLE_TAICHI_OPTIONS") == "1":  # bench compile: the environment's own
        options = {k: v for k, v in options.items() if not os.environ.get(f"TI_{k.upper()}")}
    if _state["info"] is not None:
        reset()
    kwargs = dict(arch=ti.cpu if arch == "cpu" else ti.cuda, enable_fallback=False,
                  debug=debug, random_seed=0, **options)
    if quiet:
        kwargs["log_level"] = ti.WARN
    if threads is not None:
        kwargs["cpu_max_num_threads"] = threads
    saved = os.environ.pop("TI_ARCH", None)
    try:
        if quiet:  # Taichi prints "[Taichi] Starting on arch=..." unconditionally
            import io

            with contextlib.redirect_stdout(io.StringIO()):
                ti.init(**kwargs)
        else:
            ti.init(**kwargs)
    except Exception as exc:  # Taichi raises RuntimeError (or its own) when CUDA is missing
        raise BackendUnavailable(
            f"arch={arch!r} requested but Taichi could not start it on this machine: {exc}"
        ) from None
    finally:
        if saved is not None:
            os.environ["TI_ARCH"] = saved
    actual = ti.lang.impl.current_cfg().arch
    actual_name = "cuda" if actual == ti.cuda else "cpu"
    if actual_name != arch:
        ti.reset()
        raise BackendUnavailable(f"arch={arch!r} requested but Taichi started {actual_name!r}")
    _state["generation"] += 1
    info = RuntimeInfo(arch, threads, source, _device_name(arch), _state["generation"])
    _state["info"] = info
    return info


def reset() -> None:
    """Tear Taichi down; planners built before must be rebuilt (their buffers are gone)."""
    import taichi as ti

    if _state["info"] is not None:
        ti.reset()
    _state["info"] = None
    _kernels.clear()


_kernels: dict = {}


def kernels(layers: tuple[int, ...], lanes: int, hp, record: bool, swept: bool):
    """The rollout kernels for a network, lane count, chassis and variant: built (or loaded from
    Taichi's offline cache) once per runtime, kept until :func:`reset`."""
    key = (tuple(layers), lanes, tuple(map(tuple, hp)), record, swept)
    if key not in _kernels:
        from nnsample.nn import kernels as K

        ensure_init()
        _kernels[key] = K.build(layers, lanes, hp, record=record, swept=swept)
        log = os.environ.get("NNSAMPLE_KERNEL_LOG")  # which variants a process builds
        if log:
            with open(log, "a") as f:
                info = _state["info"]
                f.write(json.dumps(dict(layers=list(layers), lanes=lanes, hp=[list(r) for r in hp],
                                        record=record, swept=swept, arch=info.arch,
                                        threads=info.threads)) + "\n")
    return _kernels[key]


def current() -> RuntimeInfo | None:
    return _state["info"]


def ensure_init() -> RuntimeInfo:
    """The current runtime, initialising the default (CPU unless the environment says) if none."""
    return _state["info"] if _state["info"] is not None else init()
