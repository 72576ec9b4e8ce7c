"""Packaging: the wheel carries the shaders, the entry points exist, and CI runs the README's
test command."""

from __future__ import annotations

import re
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from conftest import REPO


def test_ci_runs_the_readme_test_command():
    readme = (REPO / "README.md").read_text()
    blocks = re.findall(r"```sh\n(.*?)\n```", readme, re.S)
    test_command = next(b for b in blocks if "pytest" in b).strip()
    ci = (REPO / ".ci" / "run").read_text()
    assert test_command in ci
    # The README opens with exactly two set-up commands.
    setup = readme.split("## Set up", 1)[1].split("## Usage", 1)[0]
    assert len(re.findall(r"```sh\n", setup)) == 2


def test_wheel_contains_shaders_and_entry_point(tmp_path):
    pytest.importorskip("wheel")
    proc = subprocess.run([sys.executable, "-m", "pip", "wheel", str(REPO), "--no-deps", "--no-build-isolation", "-q",
                           "-w", str(tmp_path)], capture_output=True, text=True, timeout=240)
    assert proc.returncode == 0, proc.stderr[-2000:]
    wheel = next(tmp_path.glob("*.whl"))
    names = zipfile.ZipFile(wheel).namelist()
    shaders = sorted(p.name for p in (REPO / "shaders").rglob("*") if p.suffix in (".glsl", ".vert", ".frag", ".comp"))
    packed = sorted(Path(n).name for n in names if n.startswith("viewer/shaders/") and not n.endswith(".py"))
    assert packed == shaders
    entry = next(n for n in names if n.endswith("entry_points.txt"))
    assert "viewer = viewer.cli:main" in zipfile.ZipFile(wheel).read(entry).decode()


def test_shader_dir_is_found_from_an_installed_layout(tmp_path):
    """After `pip install .` the shaders sit in viewer/shaders; shader_dir() must find them there."""
    import shutil

    pkg = tmp_path / "viewer"
    shutil.copytree(REPO / "viewer", pkg)
    shutil.copytree(REPO / "shaders", pkg / "shaders")
    code = "from viewer.render.gpu.shaders import shader_dir; print(shader_dir())"
    out = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    assert Path(out.stdout.strip()) == pkg / "shaders"
