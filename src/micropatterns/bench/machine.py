"""The machine a benchmark ran on."""

from __future__ import annotations

import os
import platform

import numpy as np

from ..core import batch


def _cpu_model() -> str:
    try:
        with open("/proc/cpuinfo", encoding="ascii", errors="replace") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def machine() -> dict:
    """The platform the numbers were measured on."""
    return {
        "platform": platform.platform(),
        "cpu": _cpu_model(),
        "cpu_count": os.cpu_count(),
        "threads": batch.workers(),
        "python": platform.python_version(),
        "numpy": np.__version__,
    }
