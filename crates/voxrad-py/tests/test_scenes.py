"""Scenes from files, text and arrays, and what they hold."""

import pathlib

import numpy as np
import pytest

import voxrad
from conftest import unit_square


def test_load_builtins_with_overrides() -> None:
    names = [n for n, _ in voxrad.builtin_scenes()]
    assert names == ["cornell", "furnace", "plates"]
    scene = voxrad.load("cornell", resolution=20, directions=50, bounces=2)
    assert isinstance(scene, voxrad.Scene)
    assert (scene.resolution, scene.directions, scene.bounces) == (20, 50, 2)
    assert [m.name for m in scene.materials] == ["white", "red", "green", "light"]
    assert voxrad.Scene.load("furnace").bounces == 10


def test_load_a_file_and_toml_text(tmp_path: pathlib.Path) -> None:
    text = """
[voxels]
resolution = 8
[[materials]]
name = "grey"
reflectance = [0.5, 0.5, 0.5]
emission = [1, 1, 1]
[[objects]]
type = "box"
material = "grey"
min = [0, 0, 0]
max = [1, 1, 1]
"""
    (tmp_path / "box.toml").write_text(text)
    from_file = voxrad.load(tmp_path / "box.toml")
    from_text = voxrad.Scene.from_toml(text)
    assert from_file.triangle_count == from_text.triangle_count == 12
    assert from_file.resolution == 8
    assert from_text.bounds == ((0.0, 0.0, 0.0), (1.0, 1.0, 1.0))


def test_from_triangles_with_a_material() -> None:
    v = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0, 0, 1]], dtype=np.float32)
    f = np.array([[0, 1, 2], [0, 2, 3]], dtype=np.int32)
    scene = voxrad.Scene.from_triangles(v, f, voxrad.Material("lamp", 0.2, emission=[3, 2, 1]))
    assert scene.triangle_count == 2
    assert scene.materials[0].emission == (3.0, 2.0, 1.0)
    s = scene.solve(resolution=8, directions=20, bounces=1)
    assert np.allclose(s.radiosity, [3, 2, 1])


def test_builders_and_lights() -> None:
    scene = voxrad.Scene("room")
    grey = voxrad.Material("grey", [0.5, 0.5, 0.5])
    assert scene.add_material(grey) == 0
    assert scene.add_material(grey) == 0  # an equal material is shared
    scene.add_box([0, 0, 0], [1, 0.1, 1], "grey")
    scene.add_quad(unit_square(0.5, True), 0)
    scene.add_triangle([[0, 0, 0.2], [1, 0, 0.2], [0, 1, 0.2]], grey, two_sided=True)
    assert scene.add_mesh([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 0, 0]], [[0, 1, 2], [0, 1, 3]], grey) == 1
    assert scene.triangle_count == 12 + 2 + 1 + 1
    scene.sky = voxrad.Sky(zenith=[1, 1, 2], horizon=0.5, up=[0, 0, 3])
    scene.sun = voxrad.Sun([1, 1, 1], 100.0)
    assert scene.sky is not None and scene.sky.up == (0.0, 0.0, 1.0)
    assert scene.sun is not None and abs(sum(x * x for x in scene.sun.direction) - 1) < 1e-12
    cam = voxrad.Camera([3, 3, 3], [0.5, 0.5, 0.5], fov=50, width=64, height=48)
    scene.camera = cam
    assert scene.camera == cam
    scene.camera = None  # back to framing the bounds
    assert scene.camera != cam
    s = scene.solve(resolution=16, directions=60, bounces=2)
    assert s.irradiance.max() > 50  # the sun
    assert s.render(width=16, height=12, samples=1).shape == (12, 16, 3)


def test_from_labels_solves_on_the_volumes_own_lattice() -> None:
    # A hollow box of label 1 (walls emitting 1 and reflecting 0.5), one voxel thick, with
    # label 2 (not in the table) a cell inside it that stays empty.
    vol = np.ones((8, 8, 8), dtype=np.uint8)
    vol[1:-1, 1:-1, 1:-1] = 0
    vol[3, 3, 3] = 2
    wall = voxrad.Material("wall", 0.5, emission=1.0)
    scene = voxrad.Scene.from_labels(vol, {1: wall}, voxel_size=0.25, origin=(1, 2, 3))
    assert scene.solid_count == 1
    assert scene.bounds == ((1.0, 2.0, 3.0), (3.0, 4.0, 5.0))
    assert scene.resolution == 8
    s = scene.solve(directions=300, bounces=12)
    assert s.voxel_size == 0.25
    # Every row is a wall cell's centre: on the volume's own lattice, inside the volume.
    cell = (s.positions - np.array([1, 2, 3])) / 0.25 - 0.5
    assert np.array_equal(cell, np.round(cell))
    ijk = cell.astype(int)
    assert ijk.min() >= 0 and ijk.max() <= 7
    assert np.all(vol[ijk[:, 0], ijk[:, 1], ijk[:, 2]] == 1)
    # Outer sides see nothing but emit; the closed inside gathers the walls' light.
    inward = np.einsum("ij,ij->i", s.normals, np.array([2, 3, 4]) - s.positions) > 0
    assert inward.any() and (~inward).any()
    assert np.all(s.radiosity >= 1.0) and np.all(s.radiosity <= 2.0)
    assert s.radiosity[inward].mean() > 1.5 > s.radiosity[~inward].mean()
    # uint16 labels beyond 255.
    big = vol.astype(np.uint16) * 300
    scene16 = voxrad.Scene.from_labels(big, {300: wall})
    assert scene16.solid_count == 1
    assert len(scene16.solve(directions=20, bounces=0)) == len(voxrad.Scene.from_labels(vol, {1: wall}).solve(directions=20, bounces=0))


def test_from_labels_index_order_is_numpys() -> None:
    # One filled cell at (i, j, k) = (2, 0, 1): its centre must be there.
    vol = np.zeros((3, 2, 4), dtype=np.uint8)
    vol[2, 0, 1] = 1
    scene = voxrad.Scene.from_labels(vol, {1: voxrad.Material("m", 0.5, emission=1.0)})
    s = scene.solve(directions=20, bounces=0)
    assert s.voxel_count == 1
    assert np.array_equal(s.positions, [[2.5, 0.5, 1.5]] * len(s))
