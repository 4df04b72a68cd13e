"""The worked examples of docs/python.md run and check their own answers."""

import pathlib
import subprocess
import sys

EXAMPLES = pathlib.Path(__file__).resolve().parent.parent / "examples"


def run(name: str, *args: str) -> str:
    done = subprocess.run(
        [sys.executable, str(EXAMPLES / name), *args], capture_output=True, text=True, timeout=300
    )
    assert done.returncode == 0, done.stdout + done.stderr
    return done.stdout


def test_bake_vox(tmp_path: pathlib.Path) -> None:
    out = run("bake_vox.py", str(tmp_path))
    assert "in the sun" in out
    for name in ["tower.vox", "tower-baked.vox", "tower.png", "tower-histogram.png"]:
        assert (tmp_path / name).stat().st_size > 0, name


def test_ct_labels() -> None:
    assert "view factor slab top -> sphere" in run("ct_labels.py")


def test_convergence(tmp_path: pathlib.Path) -> None:
    out = run("convergence.py", str(tmp_path / "plot.png"))
    assert out.count("directions: F =") >= 5
    assert (tmp_path / "plot.png").read_bytes().startswith(b"\x89PNG")
