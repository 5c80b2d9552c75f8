"""A service checks its options before it opens the bus: a bad one is named even with no router."""

from __future__ import annotations

import subprocess
import sys

import pytest

from tests.helpers.procs import free_port


@pytest.mark.parametrize(
    ("main", "argv", "message"),
    [
        ("nad.services.sim.__main__", ["--scenario", "task9"], "no such file or directory"),
        (
            "nad.services.sim.__main__",
            ["--scenario", "task1a", "--rate", "0"],
            "--rate must be > 0",
        ),
        (
            "nad.services.sim.__main__",
            ["--scenario", "duo", "--serial-pty"],
            "--serial-pty emulates one robot",
        ),
        ("nad.services.organization.__main__", ["--goal", "fly"], "--goal: "),
        ("nad.services.organization.__main__", ["--network", "no-such.toml"], "no-such.toml"),
        ("nad.services.vision.__main__", ["--debug-every", "0"], "--debug-every must be >= 1"),
        ("nad.services.motion.__main__", ["--period", "0"], "--period must be > 0"),
        (
            "nad.tools.nad",
            ["record", "-o", "x.mcap", "--queue-size", "0"],
            "--queue-size must be >= 1",
        ),
        ("nad.tools.nad", ["replay", "no-such.mcap"], "no such recording"),
        ("nad.services.console.__main__", ["--scenario", "task9", "--port", "0"], "task9"),
        *(
            ("nad.services.bridge.__main__", ["--port", "/dev/null", option, value], complaint)
            for option, value, complaint in (
                ("--rate", "0", "--rate: '0' must be a number > 0"),
                ("--deadman", "soon", "--deadman: 'soon' is not a number"),
                ("--baud", "12345", "--baud: invalid choice"),
                ("--max-failures", "0", "--max-failures: '0' must be >= 1"),
            )
        ),
    ],
)
def test_a_bad_option_is_named_before_the_bus_is_opened(main, argv, message, tmp_path):
    """No router runs at the endpoint: the usage error still comes first, exit 2."""
    argv = [*argv, "--connect", f"tcp/127.0.0.1:{free_port()}"]
    script = f"from {main} import main; import sys; sys.exit(main({argv!r}))"
    done = subprocess.run(
        [sys.executable, "-c", script], cwd=tmp_path, capture_output=True, text=True, timeout=60
    )
    assert done.returncode == 2, done.stderr
    assert message.lower() in done.stderr.lower()
