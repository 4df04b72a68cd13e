"""Shared scenes for the tests: small, so that the suite runs in a minute on two cores."""

import numpy as np
import pytest

import voxrad


def unit_square(z: float, up: bool) -> np.ndarray:
    """The unit square at height z, its corners turning counter-clockwise seen from +z
    when up (lit towards +z), else from -z."""
    corners = np.array([[0, 0, z], [1, 0, z], [1, 1, z], [0, 1, z]], dtype=float)
    return corners if up else corners[::-1].copy()


@pytest.fixture
def plates() -> voxrad.Scene:
    """Two opposed black unit squares one apart; the lower emits 1 W/m²."""
    scene = voxrad.Scene("plates")
    scene.add_quad(unit_square(0.0, True), voxrad.Material("emitter", 0.0, emission=1.0))
    scene.add_quad(unit_square(1.0, False), voxrad.Material("receiver", 0.0))
    return scene


@pytest.fixture
def small_cornell() -> voxrad.Scene:
    return voxrad.load("cornell", resolution=16, directions=100, bounces=3)
