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
    # A solid furnace: a closed room of 16^3 empty cells in walls two cells thick, the
    # outer layer black (label 1), the inner one emitting 1 and reflecting 0.5 (label 2):
    # B = 2 (1 - 0.5^13) on the inside after 12 bounces, as the library's own test finds.
    n = 20
    vol = np.ones((n, n, n), dtype=np.uint8)
    vol[1:-1, 1:-1, 1:-1] = 2
    vol[2:-2, 2:-2, 2:-2] = 0
    materials = {1: voxrad.Material("outer", 0.0), 2: voxrad.Material("inner", 0.5, emission=1.0)}
    scene = voxrad.Scene.from_labels(vol, materials, voxel_size=0.25, origin=(1, 2, 3))
    assert scene.solid_count == 1
    assert scene.bounds == ((1.0, 2.0, 3.0), (6.0, 7.0, 8.0))
    assert scene.resolution == n
    # The cells that face the cavity across a face; the others (its edges and corners)
    # only touch it along an edge or at a point and carry no area.
    empty = np.pad(vol == 0, 1)
    shifted = [np.roll(empty, d, axis=a) for a in range(3) for d in (1, -1)]
    facing_cells = np.logical_or.reduce(shifted)[1:-1, 1:-1, 1:-1] & (vol == 2)
    expected = 2 * (1 - 0.5**13)
    for conserve, tolerance in [(False, 0.03), (True, 0.005)]:
        s = scene.solve(directions=400, bounces=12, conserve=conserve)
        assert s.voxel_size == 0.25
        # Every row is a wall cell's centre: on the volume's own lattice.
        cell = (s.positions - np.array([1, 2, 3])) / 0.25 - 0.5
        assert np.array_equal(cell, np.round(cell))
        i, j, k = cell.astype(int).T
        assert np.all(vol[i, j, k] == s.material + 1)
        facing = facing_cells[i, j, k]
        assert facing.sum() == 6 * 16 * 16
        b = s.radiosity[facing]
        assert abs(b.mean() / expected - 1) <= 0.01, b.mean()
        assert b.min() >= (1 - tolerance) * expected, b.min()
        assert np.all(s.radiosity[s.material == 0] == 0)


def test_from_labels_takes_uint16_labels_and_leaves_unmapped_ones_empty() -> None:
    vol = np.zeros((6, 6, 6), dtype=np.uint16)
    vol[1:5, 1:5, 1:5] = 300
    vol[2, 2, 2] = 7  # inside the cube: not a surface either way
    vol[0, 0, 0] = 9  # alone and unmapped: no voxel
    wall = voxrad.Material("wall", 0.5, emission=1.0)
    s = voxrad.Scene.from_labels(vol, {300: wall}).solve(directions=20, bounces=0)
    assert s.positions.min() >= 1 and s.positions.max() <= 5
    assert np.all(s.radiosity == 1.0)


def test_from_labels_index_order_is_numpys() -> None:
    # One filled cell at (i, j, k) = (2, 0, 1): its centre must be there.
    vol = np.zeros((3, 2, 4), dtype=np.uint8)
    vol[2, 0, 1] = 1
    scene = voxrad.Scene.from_labels(vol, {1: voxrad.Material("m", 0.5, emission=1.0)})
    s = scene.solve(directions=20, bounces=0)
    assert s.voxel_count == 1
    assert np.array_equal(s.positions, [[2.5, 0.5, 1.5]] * len(s))
