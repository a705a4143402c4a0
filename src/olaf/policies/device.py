"""Where a policy trains: ``auto``, ``cpu``, ``cuda`` / ``cuda:N`` or ``mps``, and in what precision.

``auto`` takes a CUDA GPU if torch sees one, else Apple's MPS, else the CPU. Asking for a device
torch cannot use is one clear error, not a failure deep inside the first batch. Checkpoints are
saved device-independent and load on any device (olaf.policies.checkpoint maps them to the CPU).
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator

import torch

from olaf.errors import OlafError

PRECISIONS = ("fp32", "bf16")


def resolve_device(name: str) -> torch.device:
    """The torch device ``name`` asks for, checked against what this torch build can use."""
    name = (name or "auto").strip().lower()
    if name == "auto":
        if torch.cuda.is_available():
            return torch.device("cuda")
        if _mps_available():
            return torch.device("mps")
        return torch.device("cpu")
    if name == "cpu":
        return torch.device("cpu")
    if name == "mps":
        if not _mps_available():
            raise OlafError("device 'mps' was requested but this torch cannot use Apple's MPS here")
        return torch.device("mps")
    if name == "cuda" or name.startswith("cuda:"):
        index = name.partition(":")[2]
        if index and not index.isdigit():
            raise OlafError(f"device {name!r}: expected cuda or cuda:N with N a GPU index")
        if not torch.cuda.is_available():
            build = "a CPU-only build" if torch.version.cuda is None else f"CUDA {torch.version.cuda}, no GPU visible"
            raise OlafError(f"device {name!r} was requested but CUDA is not available (torch {torch.__version__}, "
                            f"{build}); use --device cpu or auto")
        if index and int(index) >= torch.cuda.device_count():
            raise OlafError(f"device {name!r}: only {torch.cuda.device_count()} CUDA device(s) are visible")
        return torch.device(name)
    raise OlafError(f"unknown device {name!r}; use auto, cpu, cuda, cuda:N or mps")


def check_precision(precision: str) -> str:
    if precision not in PRECISIONS:
        raise OlafError(f"unknown precision {precision!r}; known: {', '.join(PRECISIONS)}")
    return precision


@contextlib.contextmanager
def autocast(device: torch.device, precision: str) -> Iterator[None]:
    """bf16 autocast for the forward pass on ``device`` (fp32: nothing changes)."""
    if check_precision(precision) == "fp32":
        yield
        return
    with torch.autocast(device_type=device.type, dtype=torch.bfloat16):
        yield


def _mps_available() -> bool:
    backend = getattr(torch.backends, "mps", None)
    return bool(backend is not None and backend.is_available())
