"""What made a run: the machine, the library versions and olaf's commit, kept in ``runs.json``.

The same config and seed give the same pipeline on one machine, and not across machines
(benchmarks/RESULTS.md, "Not the same data": Can seed 93's and 95's pretraining and interactions
differed between days' machines, and the code of both days gives one and the same policy on a third):
so each run says where it ran, and a rerun that disagrees with an archive can be told apart from a
changed result; the pretraining stage records its weights' fingerprint for the same reason.
"""

from __future__ import annotations

import os
import platform
import subprocess
from importlib import metadata
from pathlib import Path
from typing import Any

PACKAGES = ("torch", "numpy", "mujoco", "robosuite", "h5py")
# settings that change floating-point results without changing the code: MKL's numerical-reproducibility
# mode (MKL_CBWR changed the pretrained policy on one machine, 2026-12-24) and instruction caps, torch's
# and numpy's SIMD dispatch, thread counts
NUMERIC_ENV = ("MKL_CBWR", "MKL_ENABLE_INSTRUCTIONS", "ATEN_CPU_CAPABILITY", "NPY_DISABLE_CPU_FEATURES",
               "OMP_NUM_THREADS", "MKL_NUM_THREADS")
SIMD_FLAGS = ("fma", "avx2", "avx512f")  # the instruction sets the numerical libraries dispatch on


def _cpuinfo(field: str) -> str | None:
    """The first ``field`` of ``/proc/cpuinfo`` (Linux), or None."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.split(":", 1)[0].strip() == field:
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return None


def cpu_model() -> str:
    """The CPU's model name (``/proc/cpuinfo`` on Linux, else what ``platform`` says)."""
    return _cpuinfo("model name") or platform.processor() or platform.machine()


def numerics() -> dict[str, Any]:
    """What besides the code decides the floating-point results: the CPU's vendor (MKL chooses its
    kernels by vendor as well as by instruction set), which of :data:`SIMD_FLAGS` it has (None where
    ``/proc/cpuinfo`` is not there) and the :data:`NUMERIC_ENV` variables that are set."""
    flags = _cpuinfo("flags")
    return {"cpu_vendor": _cpuinfo("vendor_id"),
            "simd": None if flags is None else [f for f in SIMD_FLAGS if f in flags.split()],
            "env": {name: os.environ[name] for name in NUMERIC_ENV if name in os.environ}}


def source_commit() -> dict[str, Any] | None:
    """olaf's git commit where it runs from a checkout (and whether files differ from it), else None."""
    root = Path(__file__).resolve().parents[3]
    if not (root / ".git").exists():
        return None
    try:
        commit = subprocess.run(["git", "-C", str(root), "rev-parse", "HEAD"], capture_output=True, text=True,
                                timeout=10, check=True).stdout.strip()
        status = subprocess.run(["git", "-C", str(root), "status", "--porcelain", "--untracked-files=no", "src"],
                                capture_output=True, text=True, timeout=10, check=True).stdout
    except (OSError, subprocess.SubprocessError):
        return None
    return {"commit": commit, "src_modified": bool(status.strip())}


def machine() -> dict[str, Any]:
    """The machine and software of the process that starts a run: CPU model, the SIMD level torch
    dispatches to, logical cores, the GPUs torch sees and its CUDA, platform, Python and the numerical
    packages' versions, what else decides floating-point results (:func:`numerics`), olaf's commit.
    With the ray executor, workers on other nodes are not recorded."""
    import torch

    versions = {}
    for name in PACKAGES:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = None
    gpus = ([torch.cuda.get_device_name(i) for i in range(torch.cuda.device_count())]
            if torch.cuda.is_available() else [])
    return {"cpu": cpu_model(), "torch_cpu_capability": torch.backends.cpu.get_cpu_capability(),
            "cores": os.cpu_count(), "gpus": gpus, "cuda": torch.version.cuda if gpus else None,
            "platform": platform.platform(), "python": platform.python_version(), "packages": versions,
            "numerics": numerics(), "olaf": source_commit()}
