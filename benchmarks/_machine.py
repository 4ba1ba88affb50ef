"""What the benchmarks record about the machine they ran on (shared by every benchmark)."""

from __future__ import annotations

import os
import platform
from pathlib import Path


def cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def loadavg():
    """The 1, 5 and 15 minute load averages, or None where /proc/loadavg is missing."""
    try:
        return [float(x) for x in Path("/proc/loadavg").read_text().split()[:3]]
    except OSError:
        return None


def machine() -> dict:
    """CPU, cores, platform and the versions of the stack."""
    import jax
    import numpy as np

    import ridax

    return dict(
        cpu_model=cpu_model(),
        cpu_count=os.cpu_count(),
        cpus_available=len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else None,
        platform=platform.platform(),
        python=platform.python_version(),
        jax=jax.__version__,
        numpy=np.__version__,
        ridax=ridax.__version__,
        backend=jax.default_backend(),
        device_count=jax.device_count(),
        xla_flags=os.environ.get("XLA_FLAGS", ""),
        memory_gib=round(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES") / 2**30, 1),
    )


def force_host_devices(n: int | None) -> None:
    """Ask XLA for ``n`` CPU devices (``--xla_force_host_platform_device_count``); must run
    before jax is first imported. None: leave the flags as they are."""
    if n is not None:
        flags = os.environ.get("XLA_FLAGS", "") + f" --xla_force_host_platform_device_count={n}"
        os.environ["XLA_FLAGS"] = flags.strip()
