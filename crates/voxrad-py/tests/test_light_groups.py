"""Light groups and ambient occlusion from Python: each group's share as an array that
adds up to the radiosity and recombines like a fresh solve of the scaled lights."""

import math
from pathlib import Path

import numpy as np
import pytest

import voxrad

LAMPS = Path(__file__).resolve().parents[3] / "examples" / "lamps.toml"


def test_groups_add_up_and_rescale_like_a_fresh_solve() -> None:
    scene = voxrad.load(str(LAMPS), resolution=16, directions=150, bounces=3)
    s = scene.solve(light_groups=True, scheme="plain")
    assert s.light_groups == ["lamps", "emitters", "sky", "sun"]
    g = s.group_radiosity
    assert g.shape == (len(s), 4, 3) and g.dtype == np.float32
    assert not g.flags.writeable
    top = float(s.radiosity.max())
    assert np.abs(g.sum(axis=1) - s.radiosity).max() <= 1e-5 * top
    # With the sun off the result is the solve of the scene without its sun.
    factors = np.array([[1, 1, 1], [1, 1, 1], [1, 1, 1], [0, 0, 0]], dtype=np.float32)
    relit = (g * factors[None, :, :]).sum(axis=1)
    text = LAMPS.read_text().replace("irradiance = 3.0", "irradiance = 0.0")
    fresh = voxrad.Scene.from_toml(text, path=str(LAMPS)).solve(
        scheme="plain", resolution=16, directions=150, bounces=3
    )
    assert np.abs(relit - fresh.radiosity).max() <= 1e-5 * top


def test_ambient_occlusion_is_the_open_fraction() -> None:
    def to_corner(a: float, b: float) -> float:
        sa, sb = math.sqrt(1 + a * a), math.sqrt(1 + b * b)
        return (a / sa * math.atan(b / sa) + b / sb * math.atan(a / sb)) / (2 * math.pi)

    s = voxrad.load("plates").solve(resolution=64, directions=4000, ambient_occlusion=True)
    assert s.bounces == 1
    ao = s.radiosity[:, 0]
    assert ao.min() >= 0.0 and ao.max() <= 1.0 + 1e-5
    p = s.positions
    centre = (np.abs(p[:, 0] - 0.5) < 0.02) & (np.abs(p[:, 1] - 0.5) < 0.02)
    exact = 1 - 4 * to_corner(0.5, 0.5)
    assert abs(float(ao[centre].mean()) - exact) < 0.015 * exact


def test_relight_gives_a_solution_of_the_changed_lights() -> None:
    scene = voxrad.load(str(LAMPS), resolution=16, directions=150, bounces=3)
    s = scene.solve(light_groups=True, scheme="plain")
    relit = s.relight(scale={"lamps": 2.0}, tint={"sky": (0.5, 1.0, 2.0)}, off=["sun"])
    assert relit.light_groups == s.light_groups
    factors = np.array([[2, 2, 2], [1, 1, 1], [0.5, 1, 2], [0, 0, 0]], dtype=np.float32)
    expected = (s.group_radiosity * factors[None, :, :]).sum(axis=1)
    top = float(s.radiosity.max())
    assert np.abs(relit.radiosity - expected).max() <= 1e-5 * top
    # The relit solution renders and relights again.
    assert relit.render(width=16, height=12).shape == (12, 16, 3)
    again = relit.relight(off=["lamps"])
    assert np.abs(again.group_radiosity[:, 0]).max() == 0.0


def test_relight_refuses_what_it_cannot_do() -> None:
    scene = voxrad.load(str(LAMPS), resolution=12, directions=100, bounces=1)
    plain = scene.solve(scheme="plain")
    with pytest.raises(ValueError, match="no light groups"):
        plain.relight(scale={"lamps": 2.0})
    grouped = scene.solve(scheme="plain", light_groups=True)
    with pytest.raises(ValueError, match="lamps, emitters, sky, sun"):
        grouped.relight(scale={"lamp": 2.0})
