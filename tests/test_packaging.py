"""Installing nad puts one top-level package, ``nad``, into site-packages (nad.services, nad.sim,
nad.tools, nad.bus_schemas): generic names such as ``services`` would collide with other projects."""

from __future__ import annotations

import shutil
import subprocess
import sys
import tomllib
import zipfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
FOLDERS = ("bus_schemas", "services", "sim", "tools")


def test_every_package_of_the_repository_is_installed_under_nad():
    project = tomllib.loads((REPO / "pyproject.toml").read_text())["tool"]["setuptools"]
    assert project["package-dir"] == {f"nad.{f}": f for f in FOLDERS}
    on_disk = {
        "nad." + ".".join(p.parent.relative_to(REPO).parts)
        for f in FOLDERS
        for p in (REPO / f).rglob("__init__.py")
        if ".venv" not in p.parts and "__pycache__" not in p.parts
    }
    assert on_disk == set(project["packages"]), "pyproject.toml [tool.setuptools] packages"


def _build_wheel(tmp_path: Path, started: list) -> Path:
    """The wheel, built from a copy of what the build reads: setuptools builds in the source tree
    and would leave build/ and nad.egg-info/ in the checkout."""
    src = tmp_path / "src"
    src.mkdir()
    for name in ("pyproject.toml", "README.md"):
        shutil.copy2(REPO / name, src / name)
    for folder in FOLDERS:
        shutil.copytree(
            REPO / folder, src / folder, ignore=shutil.ignore_patterns("__pycache__", "*.pyc")
        )
    wheels = tmp_path / "wheels"
    with subprocess.Popen(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(wheels), str(src)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    ) as p:
        started.append(p)
        try:
            _out, err = p.communicate(timeout=300)
        except BaseException:
            p.kill()
            raise
    assert p.returncode == 0, err.decode(errors="replace")[-2000:]
    return wheels


def queue_ahead(runs, items) -> None:
    """The wheel built ahead, beside the tests before it (tests/conftest.py)."""
    if any(item.name == "test_the_wheel_holds_only_the_nad_namespace" for item in items):
        runs.job(("wheel",), _build_wheel)


def test_the_wheel_holds_only_the_nad_namespace(jobs):
    wheels = jobs.result(("wheel",), _build_wheel)
    (wheel,) = wheels.glob("nad-*.whl")
    tops = {name.split("/")[0] for name in zipfile.ZipFile(wheel).namelist()}
    assert {t for t in tops if not t.endswith(".dist-info")} == {"nad"}
    names = zipfile.ZipFile(wheel).namelist()
    assert (
        "nad/services/motion/core.py" in names and "nad/services/console/static/index.html" in names
    )
    assert "nad/services/ros2/msg/OrgState.msg" in names  # the nad_msgs types ship with the code
