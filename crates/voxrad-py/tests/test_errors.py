"""Bad input: the right exception type, with the library's one-line message."""

import math
import pathlib

import numpy as np
import pytest

import voxrad

GREY = voxrad.Material("grey", 0.5)
QUAD_V = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0]], dtype=float)


def one_line(e: pytest.ExceptionInfo[BaseException]) -> str:
    message = str(e.value)
    assert "\n" not in message and message, message
    return message


def test_wrong_dtypes_are_type_errors() -> None:
    with pytest.raises(TypeError, match="faces: must be an integer array, got float64") as e:
        voxrad.Scene.from_triangles(QUAD_V, np.array([[0.0, 1.0, 2.0]]), GREY)
    one_line(e)
    with pytest.raises(TypeError, match="vertices: must be real numbers"):
        voxrad.Scene.from_triangles(np.array([["a", "b", "c"]]), [[0, 1, 2]], GREY)
    with pytest.raises(TypeError, match="volume: must be an integer array of labels"):
        voxrad.Scene.from_labels(np.zeros((2, 2, 2), dtype=np.float32), {1: GREY})
    with pytest.raises(TypeError, match="material: expected a Material"):
        voxrad.Scene.from_triangles(QUAD_V, [[0, 1, 2]], 1.5)  # type: ignore[arg-type]


def test_wrong_shapes_are_value_errors() -> None:
    with pytest.raises(ValueError, match=r"vertices: must have shape \(n, 3\), got \[3, 2\]"):
        voxrad.Scene.from_triangles(QUAD_V[:, :2], [[0, 1, 2]], GREY)
    with pytest.raises(ValueError, match=r"faces: must have shape \(n, 3\)"):
        voxrad.Scene.from_triangles(QUAD_V, [0, 1, 2], GREY)
    with pytest.raises(ValueError, match=r"volume: must have shape \(n, n, n\)"):
        voxrad.Scene.from_labels(np.ones((2, 2), dtype=np.uint8), {1: GREY})
    with pytest.raises(ValueError, match=r"corners: must have shape \[4, 3\]"):
        voxrad.Scene().add_quad(QUAD_V, GREY)


def test_bad_values_name_the_field() -> None:
    nan = QUAD_V.copy()
    nan[1, 2] = math.nan
    with pytest.raises(ValueError, match=r"vertices\[1\]: is not finite") as e:
        voxrad.Scene.from_triangles(nan, [[0, 1, 2]], GREY)
    one_line(e)
    with pytest.raises(ValueError, match=r"faces\[0\]: vertex index 7 is out of range \(3 vertices\)"):
        voxrad.Scene.from_triangles(QUAD_V, [[0, 1, 7]], GREY)
    with pytest.raises(ValueError, match=r"faces\[0\]: negative vertex index -1"):
        voxrad.Scene.from_triangles(QUAD_V, [[0, 1, -1]], GREY)
    with pytest.raises(ValueError, match="reflectance: each channel must be in"):
        voxrad.Material("white", 1.0)
    with pytest.raises(ValueError, match="sun.direction: must be a nonzero vector"):
        voxrad.Sun([0, 0, 0], 1.0)
    with pytest.raises(ValueError, match="camera.fov"):
        voxrad.Camera([0, 0, 0], [1, 0, 0], fov=200)
    with pytest.raises(ValueError, match="add_box: min"):
        voxrad.Scene().add_box([1, 1, 1], [0, 0, 0], GREY)
    with pytest.raises(ValueError, match="label 0 is empty"):
        voxrad.Scene.from_labels(np.ones((2, 2, 2), dtype=np.uint8), {0: GREY})
    with pytest.raises(ValueError, match="no cell has a label with a material"):
        voxrad.Scene.from_labels(np.ones((2, 2, 2), dtype=np.uint8), {5: GREY})


def test_unknown_materials() -> None:
    scene = voxrad.Scene()
    scene.add_material(GREY)
    with pytest.raises(ValueError, match=r'unknown material "gold" \(the scene\'s materials: grey\)'):
        scene.add_quad(np.vstack([QUAD_V, [[0, 1, 0]]]), "gold")
    with pytest.raises(ValueError, match="material 4 does not exist"):
        scene.add_box([0, 0, 0], [1, 1, 1], 4)
    with pytest.raises(ValueError, match="already has a different material"):
        scene.add_material(voxrad.Material("grey", 0.25))
    # A failed call adds nothing, not even its material.
    with pytest.raises(ValueError):
        scene.add_mesh(QUAD_V, [[0, 1, 9]], voxrad.Material("new", 0.1))
    assert [m.name for m in scene.materials] == ["grey"]
    assert scene.triangle_count == 0
    with pytest.raises(ValueError, match="no surfaces"):
        scene.solve()


def test_bad_solve_arguments() -> None:
    scene = voxrad.load("plates")
    with pytest.raises(ValueError, match="--resolution: must be between 1 and 4096, got 0"):
        scene.solve(resolution=0)
    with pytest.raises(ValueError, match="--directions"):
        scene.solve(directions=-5)
    with pytest.raises(ValueError, match="--tolerance"):
        scene.solve(tolerance=2.0)
    with pytest.raises(ValueError, match="--threads"):
        scene.solve(threads=0)
    with pytest.raises(TypeError, match="progress: expected a callable"):
        scene.solve(progress=3)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="--max-voxels"):
        scene.solve(resolution=64, max_voxels=10)


def test_files(tmp_path: pathlib.Path) -> None:
    with pytest.raises(FileNotFoundError, match="cannot read scene file") as e:
        voxrad.load(tmp_path / "nope.toml")
    one_line(e)
    bad = tmp_path / "bad.toml"
    bad.write_text("[voxels]\nresolution = 0\n")
    with pytest.raises(ValueError, match="bad.toml:2: voxels.resolution"):
        voxrad.load(bad)
    with pytest.raises(ValueError, match="unknown material"):
        voxrad.Scene.from_toml('[[objects]]\ntype = "box"\nmaterial = "x"\nmin = [0,0,0]\nmax = [1,1,1]\n')
    with pytest.raises(FileNotFoundError):
        voxrad.load("plates").solve(checkpoint=tmp_path / "no" / "such" / "dir.ckpt")
    with pytest.raises(FileNotFoundError, match="no such checkpoint"):
        voxrad.load("plates").solve(resume=tmp_path / "missing.ckpt")


def test_a_rust_panic_is_a_runtime_error() -> None:
    with pytest.raises(RuntimeError, match="internal error in voxrad .*: boom"):
        voxrad._voxrad._panic("boom")
