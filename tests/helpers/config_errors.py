"""One assertion for the config loaders' error tests: each bad file is refused, naming itself."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from pathlib import Path

import pytest


def assert_each_refused(
    path: Path, load: Callable[[Path], object], error: type[Exception], bad: Mapping[str, str]
) -> None:
    """Write each text of ``bad`` to ``path``: ``load`` raises ``error`` matching its pattern, and
    the message names the file."""
    for text, pattern in bad.items():
        path.write_text(text)
        with pytest.raises(error, match=pattern) as err:
            load(path)
        assert str(path) in str(err.value), text
