"""Checkpoints: atomic, checksummed, tied to the config hash (issue 3, item 4).

A checkpoint is one ``.npz`` holding the solver state (arrays in their sorted order, taken right
after a neighbour rebuild), the config hash, the package version and a SHA-256 over every array's
bytes.  It is written under a temporary name and renamed, so a killed run keeps the previous one.
"""

from __future__ import annotations

import hashlib
import zipfile
from pathlib import Path

import numpy as np

from .. import __version__
from ..atomic import atomic_path
from ..errors import DataError

FORMAT_VERSION = 1


def _digest(arrays: dict) -> str:
    h = hashlib.sha256()
    for key in sorted(arrays):
        a = np.ascontiguousarray(arrays[key])
        h.update(key.encode())
        h.update(str(a.dtype).encode())
        h.update(str(a.shape).encode())
        h.update(a.tobytes())
    return h.hexdigest()


def save_checkpoint(path: str | Path, state: dict, config_hash: str) -> None:
    """Write ``state`` (name → array) atomically with its checksum and config hash."""
    arrays = {f"state__{k}": np.asarray(v) for k, v in state.items()}
    meta = {"format_version": np.asarray(FORMAT_VERSION), "config_hash": np.asarray(config_hash),
            "surfsph_version": np.asarray(__version__)}
    arrays.update(meta)
    arrays["sha256"] = np.asarray(_digest(arrays))
    with atomic_path(path, suffix=".npz") as tmp:
        with open(tmp, "wb") as fh:
            np.savez(fh, **arrays)


def load_checkpoint(path: str | Path, config_hash: str) -> dict:
    """Read and verify a checkpoint; refuse a corrupt, truncated or mismatched one (DataError)."""
    p = Path(path)
    hint = f"delete {p} to start the run from the beginning"
    try:
        with np.load(p, allow_pickle=False) as data:
            arrays = {k: data[k] for k in data.files}
    except (zipfile.BadZipFile, zipfile.LargeZipFile, OSError, ValueError, EOFError, KeyError,
            NotImplementedError, RuntimeError) as exc:
        # NotImplementedError / RuntimeError: zipfile's answer to a flipped compression-method,
        # version or flag field ("compression method not supported", "file is encrypted")
        raise DataError(f"checkpoint {p} is corrupt or truncated ({type(exc).__name__}); {hint}") from None
    if "sha256" not in arrays or "config_hash" not in arrays:
        raise DataError(f"checkpoint {p} is not a surfsph checkpoint; {hint}")
    stored = str(arrays.pop("sha256"))
    if _digest(arrays) != stored:
        raise DataError(f"checkpoint {p} fails its checksum (corrupt); {hint}")
    if int(arrays["format_version"]) != FORMAT_VERSION:
        raise DataError(f"checkpoint {p} has format {int(arrays['format_version'])}, this surfsph reads "
                        f"{FORMAT_VERSION}; {hint}")
    if str(arrays["config_hash"]) != config_hash:
        raise DataError(f"checkpoint {p} was written for config {arrays['config_hash']}, not the current "
                        f"{config_hash} (the case's settings changed); {hint}")
    return {k[len("state__"):]: v for k, v in arrays.items() if k.startswith("state__")}
