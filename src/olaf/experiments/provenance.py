"""What made a run: the machine, the library versions and olaf's commit, kept in ``runs.json``.

The same config and seed give the same pipeline on one machine, and apparently not across kinds
(benchmarks/RESULTS.md, "Not the same data": Can seed 93's demos, pretraining and interactions
differed between two days' machines): so each run says where it ran, and a rerun that disagrees
with an archive can be told apart from a changed result.
"""

from __future__ import annotations

import os
import platform
import subprocess
from importlib import metadata
from pathlib import Path
from typing import Any

PACKAGES = ("torch", "numpy", "mujoco", "robosuite", "h5py")


def cpu_model() -> str:
    """The CPU's model name (``/proc/cpuinfo`` on Linux, else what ``platform`` says)."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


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
    packages' versions, olaf's commit. With the ray executor, workers on other nodes are not recorded."""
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
            "olaf": source_commit()}
