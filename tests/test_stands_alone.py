"""The product stands alone: no tracked file names a path outside the repository, and what the
emulator reads ships inside it."""
from __future__ import annotations

import re
import subprocess
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
# absolute paths to where a checkout sits on a developer's machine, and the project's shared folder
FORBIDDEN = [
    re.compile(r"(?<![\w.])\.\./shared\b"),
    re.compile(r"(?<![\w.])/wor[k]/"),  # a class, so the pattern does not match its own text
    re.compile(r"(?<![\w.])/home/\w"),
    re.compile(r"(?<![\w.])/root/\w"),
]
BINARY_SUFFIXES = {".mcap", ".png", ".jpg", ".npz", ".npy", ".so", ".pyc", ".stl", ".gz", ".zst"}


def tracked_files() -> list[Path]:
    try:
        out = subprocess.run(["git", "ls-files", "-z"], cwd=REPO, capture_output=True, check=True).stdout
    except (OSError, subprocess.CalledProcessError):
        pytest.skip("not a git checkout")
    return [Path(p) for p in out.decode().split("\0") if p]


def offending_lines(text: str, patterns=FORBIDDEN) -> list[str]:
    return [line.strip() for line in text.splitlines() if any(p.search(line) for p in patterns)]


def test_the_check_finds_what_it_is_for():
    # the examples are built from pieces, so this file names no such path itself
    up, shared, work, home = "..", "shared", "work", "home"
    assert offending_lines(f'OBJECTS_DIR = Path("/{work}/{shared}/objects")')
    assert offending_lines(f"copied from {up}/{shared}/objects")
    assert offending_lines(f"see /{home}/alice/binpick/README.md")
    assert not offending_lines("echo 19 > /proc/self/autogroup; ls /usr/share/common-licenses; sim/assets/objects")


def test_no_tracked_file_names_a_path_outside_the_repository():
    bad = []
    for rel in tracked_files():
        if rel.suffix.lower() in BINARY_SUFFIXES:
            continue
        path = REPO / rel
        if not path.is_file():
            continue
        try:
            text = path.read_text(encoding="utf-8")
        except UnicodeDecodeError:
            continue
        bad += [f"{rel}: {line}" for line in offending_lines(text)]
    assert not bad, "paths outside the repository:\n" + "\n".join(bad[:20])


def test_the_emulator_reads_its_meshes_from_the_repository(monkeypatch):
    monkeypatch.delenv("BINPICK_OBJECTS_DIR", raising=False)
    import importlib

    import sim.parts.meshes as meshes

    meshes = importlib.reload(meshes)
    root = meshes.OBJECTS_DIR.resolve()
    assert root.is_relative_to(REPO), root
    for name in meshes.YCB_BIN_SIZED:
        assert (root / "ycb" / name / "visual.obj").is_file()
        assert list((root / "ycb" / name / "collision").glob("hull_*.obj"))
    assert len(list((root / "random").glob("*/*.obj"))) == 300
    assert (root / "README.md").is_file() and (root / "LICENSES").is_dir()


def test_a_missing_mesh_is_a_scene_error_naming_the_file(tmp_path):
    import numpy as np

    from sim.errors import SceneError
    from sim.parts import meshes

    with pytest.raises(SceneError, match=r"random/007/007\.obj"):
        meshes.blob("b", 7, np.random.default_rng(0), root=tmp_path)
