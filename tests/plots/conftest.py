"""The golden recording's figures, drawn once for every test that reads them (drawing them all
takes seconds)."""

from __future__ import annotations

import pytest

from nad.tools.commands.plot_cli import plot_recording
from tests.plots.plot_helpers import GOLDEN


@pytest.fixture(scope="session")
def plotted(tmp_path_factory):
    """(folder, files written, warnings, info lines) of ``nad plot`` on the golden recording."""
    out = tmp_path_factory.mktemp("golden")
    said: list[str] = []
    written, warnings = plot_recording(GOLDEN, out, say=said.append, warn_to=lambda _: None)
    return out, written, warnings, said
