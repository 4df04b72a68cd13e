"""Arrays out: shapes, dtypes, no copy, read-only, and the same values --npy writes."""

import os
import pathlib
import shutil
import subprocess

import numpy as np
import pytest

import voxrad

FIELDS = ["positions", "normals", "radiosity", "irradiance", "voxel_side", "material", "area"]


def test_arrays_have_the_documented_shapes_and_dtypes(small_cornell: voxrad.Scene) -> None:
    s = small_cornell.solve()
    n = len(s)
    assert n > 100
    for name in ["positions", "normals", "radiosity", "irradiance"]:
        a = getattr(s, name)
        assert a.shape == (n, 3) and a.dtype == np.float32, name
        assert np.isfinite(a).all(), name
    assert s.voxel_side.shape == (n, 2) and s.voxel_side.dtype == np.uint32
    assert s.material.shape == (n,) and s.material.dtype == np.uint32
    assert set(np.unique(s.material)) == {0, 1, 2, 3}
    assert s.area.shape == (n,) and s.area.dtype == np.float32
    assert np.all(s.area >= 0) and s.area.max() > 0
    assert np.allclose(np.linalg.norm(s.normals, axis=1), 1.0, atol=1e-5)
    # The light's sides emit: the brightest rows are material 3 ("light").
    light = s.scene.materials[3]
    assert light.name == "light"
    assert s.material[np.argmax(s.radiosity[:, 0])] == 3


def test_arrays_are_views_of_the_solution_without_a_copy(small_cornell: voxrad.Scene) -> None:
    s = small_cornell.solve()
    for name in FIELDS:
        a = getattr(s, name)
        assert a.base is s, name
        assert not a.flags["OWNDATA"], name
        assert not a.flags["WRITEABLE"], name
        with pytest.raises(ValueError, match="read-only"):
            a[0] = 0
    # Two reads are two views of the same memory.
    assert s.radiosity.__array_interface__["data"][0] == s.radiosity.__array_interface__["data"][0]
    # A view keeps the solution alive after the last name for it is gone.
    b = s.radiosity
    expected = b.copy()
    del s
    import gc

    gc.collect()
    assert np.array_equal(b, expected)


def test_arrays_equal_what_save_writes_as_npy(small_cornell: voxrad.Scene, tmp_path: pathlib.Path) -> None:
    s = small_cornell.solve(threads=1)
    s.save(tmp_path / "arrays")
    for name in FIELDS:
        on_disk = np.load(tmp_path / "arrays" / f"{name}.npy")
        mine = getattr(s, name)
        assert on_disk.dtype == mine.dtype and on_disk.shape == mine.shape, name
        assert on_disk.tobytes() == mine.tobytes(), name


def cli() -> str | None:
    """The voxrad CLI: $VOXRAD_CLI, else the workspace's release build, else PATH."""
    if os.environ.get("VOXRAD_CLI"):
        return os.environ["VOXRAD_CLI"]
    built = pathlib.Path(__file__).resolve().parents[3] / "target" / "release" / "voxrad"
    return str(built) if built.exists() else shutil.which("voxrad")


@pytest.mark.skipif(
    cli() is None and not os.environ.get("CI"), reason="no voxrad CLI built (CI always has one)"
)
def test_arrays_equal_the_clis_npy_bit_for_bit(tmp_path: pathlib.Path) -> None:
    exe = cli()
    assert exe is not None, "CI builds the CLI first: set VOXRAD_CLI"
    args = ["--resolution", "16", "--directions", "100", "--bounces", "3", "--threads", "1"]
    subprocess.run(
        [exe, "solve", "cornell", "-o", str(tmp_path / "c.ply"), "--npy", str(tmp_path / "npy"), *args],
        check=True,
        capture_output=True,
    )
    s = voxrad.load("cornell").solve(resolution=16, directions=100, bounces=3, threads=1)
    for name in FIELDS:
        theirs = np.load(tmp_path / "npy" / f"{name}.npy")
        mine = getattr(s, name)
        assert theirs.dtype == mine.dtype and theirs.shape == mine.shape, name
        assert theirs.tobytes() == mine.tobytes(), name


def test_dense_grid_holds_the_rows_at_their_voxels(small_cornell: voxrad.Scene) -> None:
    s = small_cornell.solve()
    grid = s.dense("radiosity")
    assert grid.shape == (*s.dims, 3) and grid.dtype == np.float32
    assert grid.flags["OWNDATA"] or grid.base is not None
    front = s.voxel_side[:, 1] == 0
    nx, ny, nz = s.dims
    # Voxel index is x then y then z order of the grid: recover (i, j, k) from the centres.
    ijk = np.floor((s.positions[front] - np.array(s.origin)) / s.voxel_size).astype(int)
    assert np.array_equal(grid[ijk[:, 0], ijk[:, 1], ijk[:, 2]], s.radiosity[front])
    assert np.isnan(grid[..., 0]).sum() == nx * ny * nz - front.sum()
    normals = s.dense("normals")
    assert np.array_equal(normals[ijk[:, 0], ijk[:, 1], ijk[:, 2]], s.normals[front])
    with pytest.raises(ValueError, match="unknown field"):
        s.dense("flux")  # type: ignore[arg-type]


def test_stats_have_the_clis_keys(small_cornell: voxrad.Scene) -> None:
    s = small_cornell.solve()
    st = s.stats
    for key in ["voxels", "directions", "bounces", "resolution", "voxel_size", "seconds", "bounce_flux"]:
        assert key in st, key
    assert st["voxels"] == s.voxel_count and st["bounces"] == s.bounces == 3
    assert len(st["bounce_flux"]) == 3 + 1  # bounce 0 (the emission) too


def test_render_and_to_srgb8(small_cornell: voxrad.Scene) -> None:
    s = small_cornell.solve()
    img = s.render(width=40, height=30, samples=1)
    assert img.shape == (30, 40, 3) and img.dtype == np.float32
    assert np.isfinite(img).all() and img.max() > 0
    rgb = voxrad.to_srgb8(img)
    assert rgb.shape == img.shape and rgb.dtype == np.uint8
    assert rgb.max() > 0
    fc = s.render(width=20, height=20, samples=1, false_color=True)
    assert fc.shape == (20, 20, 3)
    with pytest.raises(ValueError, match="tone"):
        voxrad.to_srgb8(img, tone_map="filmic")  # type: ignore[arg-type]


def test_save_writes_every_export_by_extension(small_cornell: voxrad.Scene, tmp_path: pathlib.Path) -> None:
    s = small_cornell.solve()
    for name in ["v.ply", "v.vox", "v.glb", "v.gltf", "i.png", "i.exr", "s.json"]:
        s.save(tmp_path / name, width=16, height=16, samples=1)
        assert (tmp_path / name).stat().st_size > 0, name
    s.save(tmp_path / "baked.ply", baked=True)
    assert (tmp_path / "baked.ply").read_bytes().startswith(b"ply")
    assert (tmp_path / "i.png").read_bytes().startswith(b"\x89PNG")
    with pytest.raises(ValueError, match="unknown output format"):
        s.save(tmp_path / "v.xyz")
    with pytest.raises(FileNotFoundError):
        s.save(tmp_path / "missing" / "v.ply")


def test_probes_read_the_surface_where_the_normal_faces_it(plates: voxrad.Scene) -> None:
    s = plates.solve(resolution=32, directions=400, bounces=1)
    b, h = s.probes([[0.5, 0.5, 1.0], [0.5, 0.5, 5.0]], [[0, 0, -1], [0, 0, 1]])
    assert b.shape == h.shape == (2, 3) and b.dtype == np.float32
    # Under the centre of a unit square one apart, the point form factor is 0.2395.
    assert abs(h[0, 0] - 0.2395) < 0.03
    assert np.isnan(h[1]).all()
    with pytest.raises(ValueError, match="points and normals"):
        s.probes([[0, 0, 0]], [[0, 0, 1], [0, 0, 1]])


def test_to_pyvista_is_optional(small_cornell: voxrad.Scene) -> None:
    s = small_cornell.solve()
    try:
        import pyvista  # type: ignore[import-not-found, unused-ignore]  # noqa: F401
    except ImportError:
        with pytest.raises(ImportError, match="pip install pyvista"):
            s.to_pyvista()
    else:
        cloud = s.to_pyvista()
        assert cloud.n_points == len(s)
