"""The secure bus's files: private, named when missing or exposed, rewritten private."""

from __future__ import annotations

import os
import stat
import subprocess

import pytest

from nad.services.runtime.config import BusConfigError, BusSettings
from nad.tools.security.bus_acl import users
from nad.tools.security.secure_bus import write_secure_bus
from tests.helpers.procs import nad
from tests.helpers.secure_bus import make_secure_dir


def test_force_over_readable_files_writes_them_private_again(tmp_path):
    write_secure_bus(tmp_path)
    for path in tmp_path.iterdir():
        path.chmod(0o644)
    for path in write_secure_bus(tmp_path):
        assert stat.S_IMODE(path.stat().st_mode) == 0o600, path


def test_a_missing_client_key_is_named_before_the_bus_is_opened(tmp_path):
    folder = make_secure_dir(tmp_path / "secure", 7447)
    (folder / "motion-key.pem").unlink()
    with pytest.raises(BusConfigError) as err:
        BusSettings.from_env(env={}, zenoh_config_file=str(folder / "motion.json5"))
    assert "connect_private_key" in str(err.value) and "motion-key.pem" in str(err.value)


def _run_secure(folder) -> subprocess.CompletedProcess:
    return nad(
        "run",
        "--secure",
        str(folder),
        "--scenario",
        "task1a",
        "--timeout",
        "5",
        "--no-plots",
        timeout=120,
    )


def test_nad_run_secure_refuses_exposed_or_missing_secrets_naming_the_file(tmp_path):
    folder = make_secure_dir(tmp_path / "secure", 7447)
    os.chmod(folder / "vision.json5", 0o644)
    r = _run_secure(folder)
    assert r.returncode == 2 and f"{folder / 'vision.json5'}: mode 0644" in r.stderr, r.stderr
    os.chmod(folder / "vision.json5", 0o600)
    (folder / "sim-key.pem").unlink()
    r = _run_secure(folder)
    assert r.returncode == 2 and "sim-key.pem" in r.stderr, r.stderr


def test_every_user_has_a_password_of_its_own(tmp_path):
    write_secure_bus(tmp_path)
    lines = (tmp_path / "users.txt").read_text().splitlines()
    assert [line.split(":")[0] for line in lines] == list(users())
    assert len({line.split(":", 1)[1] for line in lines}) == len(lines)
