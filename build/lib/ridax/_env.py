"""The process environment JAX reads, checked before JAX starts its backend.

XLA aborts the whole process (no Python exception) on an unknown or malformed flag in
``XLA_FLAGS``, and an unavailable ``JAX_PLATFORMS`` fails deep inside JAX. The command line calls
:func:`check` first: where either variable is set, a child process starts the backend once,
and a failure becomes one ValueError naming the variable and XLA's reason. A setting that
started once is remembered (a stamp file in the temp dir, keyed by the settings and jaxlib's
version), so the check costs a child process only the first time.
"""

from __future__ import annotations

import hashlib
import importlib.metadata
import os
import re
import subprocess
import sys
import tempfile
from pathlib import Path

#: The most host devices ``--xla_force_host_platform_device_count`` may ask for.
MAX_HOST_DEVICES = 1024
_COUNT = re.compile(r"--xla_force_host_platform_device_count=(\S*)")


def check() -> None:
    """ValueError, in one line, when ``XLA_FLAGS`` or ``JAX_PLATFORMS`` would not start JAX."""
    flags, platforms = os.environ.get("XLA_FLAGS", ""), os.environ.get("JAX_PLATFORMS", "")
    if not flags.strip() and not platforms.strip():
        return
    for value in _COUNT.findall(flags):
        if not value.isdigit() or not 1 <= int(value) <= MAX_HOST_DEVICES:
            raise ValueError(
                f"XLA_FLAGS: --xla_force_host_platform_device_count={value} is not a device count this machine can "
                f"give (a whole number 1..{MAX_HOST_DEVICES})"
            )
    try:
        jaxlib = importlib.metadata.version("jaxlib")
    except importlib.metadata.PackageNotFoundError:
        jaxlib = "?"
    key = hashlib.sha256(f"{flags}\0{platforms}\0{jaxlib}\0{sys.executable}".encode()).hexdigest()[:16]
    stamp = Path(tempfile.gettempdir()) / f"ridax-env-ok-{os.getuid() if hasattr(os, 'getuid') else 0}-{key}"
    if stamp.exists():
        return
    child = subprocess.run(
        [sys.executable, "-c", "import jax; jax.devices()"], capture_output=True, text=True, timeout=600
    )
    if child.returncode != 0:
        raise ValueError(f"{_culprit(flags, platforms)}: {_reason(child.stderr)}; fix or unset it")
    try:
        stamp.touch()
    except OSError:
        pass


def _culprit(flags: str, platforms: str) -> str:
    named = [f"XLA_FLAGS={flags!r}" if flags.strip() else "", f"JAX_PLATFORMS={platforms!r}" if platforms else ""]
    return " and ".join(n for n in named if n) + " would not start JAX"


def _reason(stderr: str) -> str:
    """The line of the child's error output that says what failed."""
    lines = [line.strip() for line in stderr.splitlines() if line.strip()]
    for pattern in ("Unknown flag", "Couldn't interpret", "Illegal", "RuntimeError:", "Error:"):
        for line in lines:
            if pattern in line:
                return re.sub(r"^[EFW]\d{4} [\d:.]+\s+\d+ \S+\] ", "", line)
    return lines[-1] if lines else "the backend did not start"
