"""The ``nad.run`` metadata record: what was run, with which network file and software versions."""

from __future__ import annotations

import hashlib
import platform
from importlib import metadata as importlib_metadata
from pathlib import Path

RUN_METADATA = "nad.run"

# Distribution name -> metadata field; zenoh's distribution is called eclipse-zenoh.
_VERSIONED = {
    "nad": "nad_version",
    "eclipse-zenoh": "zenoh_version",
    "mcap": "mcap_version",
    "msgspec": "msgspec_version",
}


def file_sha256(path: str | Path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 16), b""):
            digest.update(block)
    return digest.hexdigest()


def run_metadata(
    *, scenario: str = "", goal: str = "", network_file: str | Path | None = None, **extra: str
) -> dict[str, str]:
    """Metadata for :class:`RecordingWriter`: scenario, goal, network file + sha256, versions.

    ``extra`` fields are added as given (values must be strings). A missing package reports
    ``"not installed"`` instead of failing, so recording never depends on it.
    """
    meta = {"scenario": scenario, "goal": goal, "python_version": platform.python_version()}
    if network_file is not None:
        meta["network_file"] = str(network_file)
        meta["network_sha256"] = file_sha256(network_file)
    for dist, name in _VERSIONED.items():
        try:
            meta[name] = importlib_metadata.version(dist)
        except importlib_metadata.PackageNotFoundError:
            meta[name] = "not installed"
    for name, value in extra.items():
        if not isinstance(value, str):
            raise TypeError(
                f"run metadata field {name!r} must be a string, got {type(value).__name__}"
            )
        meta[name] = value
    return meta
