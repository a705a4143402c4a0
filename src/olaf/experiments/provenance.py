"""What made a run: the machine, the library versions and olaf's commit, kept in ``runs.json``.

The same config and seed give the same pipeline on one machine, and not across machines: Can seed
93's and 95's demos, pretraining and interactions differed between days, whose machines and
installed packages nothing recorded, and the code of two of those days makes one and the same
pretrained policy on a third machine (benchmarks/RESULTS.md, "The same config on another day").
So each run says where it ran and what besides the code decides its floating-point results, and
the pretraining stage records its weights' fingerprint; only a rerun on the machine a run names
tells a changed result from another machine's draw.
"""

from __future__ import annotations

import hashlib
import os
import platform
import subprocess
from importlib import metadata
from pathlib import Path
from typing import Any

PACKAGES = ("torch", "numpy", "mujoco", "robosuite", "h5py")
# settings that change floating-point results without changing the code: MKL's numerical-reproducibility
# mode (MKL_CBWR changed a pretraining's rollouts on one machine, 2026-12-24), its instruction caps and
# vendor override, oneDNN's and OpenBLAS's kernel choice, torch's and numpy's SIMD dispatch, thread counts
NUMERIC_ENV = ("MKL_CBWR", "MKL_ENABLE_INSTRUCTIONS", "MKL_DEBUG_CPU_TYPE", "ONEDNN_MAX_CPU_ISA",
               "DNNL_MAX_CPU_ISA", "OPENBLAS_CORETYPE", "ATEN_CPU_CAPABILITY", "NPY_DISABLE_CPU_FEATURES",
               "OMP_NUM_THREADS", "MKL_NUM_THREADS")
SIMD_FLAGS = ("fma", "avx2", "avx512f")  # the x86 instruction sets the numerical libraries dispatch on
CPUINFO = Path("/proc/cpuinfo")


def _cpuinfo(path: Path = CPUINFO) -> dict[str, str]:
    """Each field of ``path`` (Linux's ``/proc/cpuinfo``) as its first processor lists it, read once;
    empty where there is no such file (not Linux)."""
    fields: dict[str, str] = {}
    try:
        text = path.read_text()
    except OSError:
        return fields
    for line in text.splitlines():
        if ":" in line:
            name, value = line.split(":", 1)
            fields.setdefault(name.strip(), value.strip())
    return fields


def cpu_model() -> str:
    """The CPU's model name (``/proc/cpuinfo`` on Linux, else what ``platform`` says)."""
    return _cpuinfo().get("model name") or platform.processor() or platform.machine()


def cpu_id(fields: dict[str, str]) -> str | None:
    """The x86 CPU's family, model and stepping (``"26-2-1"``) from its :func:`_cpuinfo` fields, which
    name its microarchitecture where a virtual machine's model name does not: two machines that both
    said "AMD EPYC" with AVX-512 made other demos and weights from one config (2026-12-24 and
    2026-12-25); None where one of the three is missing (not Linux on x86)."""
    parts = [fields.get(name) for name in ("cpu family", "model", "stepping")]
    return None if None in parts else "-".join(parts)  # type: ignore[arg-type]


def flags_digest(flags: str | None) -> str | None:
    """16 hex digits of SHA-256 over the CPU's sorted flag set (its instruction sets and the other
    flags the kernel lists): equal exactly when two machines list the same flags, whatever their
    order (the whole list is too long to keep in every run record)."""
    if flags is None:
        return None
    return hashlib.sha256(" ".join(sorted(set(flags.split()))).encode()).hexdigest()[:16]


def numerics(cpuinfo: Path = CPUINFO) -> dict[str, Any]:
    """What besides the code decides the floating-point results: the CPU's vendor (MKL chooses its
    kernels by vendor as well as by instruction set), its family, model and stepping
    (:func:`cpu_id`), which of the x86 :data:`SIMD_FLAGS` it has and a digest of all its flags
    (:func:`flags_digest`; None where ``cpuinfo`` has no ``flags`` line, e.g. not Linux on x86),
    the BLAS torch was built with, and the :data:`NUMERIC_ENV` variables that are set."""
    import torch

    fields = _cpuinfo(cpuinfo)
    flags = fields.get("flags")
    return {"cpu_vendor": fields.get("vendor_id"), "cpu_id": cpu_id(fields),
            "simd": None if flags is None else [f for f in SIMD_FLAGS if f in flags.split()],
            "flags_digest": flags_digest(flags),
            "torch_mkl": torch.backends.mkl.is_available(),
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
