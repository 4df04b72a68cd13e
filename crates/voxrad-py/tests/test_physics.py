"""Physics from Python, against analytic answers."""

import math

import numpy as np

import voxrad


def parallel_squares_form_factor(side: float, gap: float) -> float:
    """Howell C-11: directly opposed parallel rectangles (here squares of `side`, `gap`
    apart), the exact form factor."""
    x = y = side / gap
    a, b = 1 + x * x, 1 + y * y
    return (2 / (math.pi * x * y)) * (
        math.log(math.sqrt(a * b / (1 + x * x + y * y)))
        + x * math.sqrt(b) * math.atan(x / math.sqrt(b))
        + y * math.sqrt(a) * math.atan(y / math.sqrt(a))
        - x * math.atan(x)
        - y * math.atan(y)
    )


def test_the_analytic_form_factor() -> None:
    assert abs(parallel_squares_form_factor(1.0, 1.0) - 0.19982) < 1e-4


def test_furnace_radiosity_is_two_everywhere() -> None:
    # Every wall emits 1 and reflects 0.5: B = 1 / (1 - 0.5) = 2, and after k bounces
    # 2 (1 - 0.5^(k+1)).
    s = voxrad.load("furnace", resolution=12, directions=300, bounces=12).solve()
    expected = 2 * (1 - 0.5**13)
    assert len(s) > 500
    assert np.abs(s.radiosity - expected).max() <= 0.005 * expected
    # Irradiance H with B = E + rho H: H = 2 as well.
    assert np.abs(s.irradiance - expected).max() <= 0.01 * expected


def test_plates_receiver_irradiance_is_the_form_factor() -> None:
    s = voxrad.load("plates", resolution=32, directions=1000).solve()
    receiver = s.scene.materials.index(next(m for m in s.scene.materials if m.name == "receiver"))
    rows = s.material == receiver
    assert rows.sum() >= 32 * 32
    f = parallel_squares_form_factor(1.0, 1.0)
    # Area-weighted: the power the receiver gets over its area.
    area = s.area[rows]
    got = float((s.irradiance[rows, 0] * area).sum() / area.sum())
    assert abs(got - f) < 0.03 * f, (got, f)
    assert abs(area.sum() - 1.0) < 0.01, "the unit square's area"
    # Black plates: nothing is reflected, the emitter's radiosity is its emission.
    assert np.all(s.radiosity[s.material == 0] == 1.0)


def test_a_closed_scene_absorbs_what_it_emits() -> None:
    # Grey walls, one glowing: after enough bounces the absorbed power equals the emitted.
    s = voxrad.load("furnace", resolution=10, directions=200, bounces=40, conserve=True).solve()
    power = s.stats["power"]
    emitted, absorbed = power["emitted"][0], power["absorbed"][0]
    assert abs(absorbed - emitted) < 1e-3 * emitted, power
    # The same sums from the arrays: area x E and area x (1 - rho) x H.
    a = s.area.astype(np.float64)
    assert abs((a * 1.0).sum() - emitted) < 1e-3 * emitted
    assert abs((a * 0.5 * s.irradiance[:, 0]).sum() - absorbed) < 1e-3 * absorbed
