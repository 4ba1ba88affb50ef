"""ridax's version: the release, and a hash of the package's own Python sources as its PEP 440
local part (``0.2.0+1a2b3c4d5e``), so that any change to the code that makes results changes
the version recorded in sweep manifests, checkpoints and reports."""

from __future__ import annotations

import hashlib
from pathlib import Path

RELEASE = "0.2.0"


def source_hash() -> str:
    """The first 10 hex digits of the SHA-256 over every ``ridax/**/*.py`` file (path and bytes,
    in sorted order; this file excluded)."""
    root = Path(__file__).resolve().parent
    digest = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        if path.name == "_version.py" or "__pycache__" in path.parts:
            continue
        digest.update(path.relative_to(root).as_posix().encode())
        digest.update(b"\0")
        digest.update(path.read_bytes())
    return digest.hexdigest()[:10]


__version__ = f"{RELEASE}+{source_hash()}"


def versions() -> dict[str, str]:
    """What a written report records: ridax's version and jax's (imports jax)."""
    import jax

    return {"ridax": __version__, "jax": jax.__version__}
