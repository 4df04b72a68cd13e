"""The solve: progress, checkpoints, the GIL released, cancelling and Ctrl-C, memory."""

import os
import pathlib
import signal
import threading
import time

import numpy as np
import pytest

import voxrad


def long_scene() -> voxrad.Scene:
    """A solve of tens of seconds on two cores: long enough to stop it midway."""
    return voxrad.load("cornell", resolution=64, directions=3000, bounces=200)


def test_progress_reports_bounces_and_fractions() -> None:
    calls: list[tuple[int, float]] = []
    s = voxrad.load("cornell").solve(
        resolution=24, directions=300, bounces=4, progress=lambda b, f: calls.append((b, f))
    )
    assert calls[-1] == (4, 1.0)
    assert all(0 <= b <= 4 and 0.0 <= f <= 1.0 for b, f in calls)
    assert [b for b, _ in calls] == sorted(b for b, _ in calls)
    assert s.bounces == 4


def test_an_exception_in_progress_stops_the_solve() -> None:
    def stop(bounce: int, fraction: float) -> None:
        raise RuntimeError("enough")

    started = time.monotonic()
    with pytest.raises(RuntimeError, match="enough"):
        long_scene().solve(progress=stop)
    assert time.monotonic() - started < 20


def test_checkpoints_resume_to_the_same_answer(tmp_path: pathlib.Path) -> None:
    scene = voxrad.load("cornell", resolution=16, directions=100)
    ckpt = tmp_path / "run.ckpt"
    scene.solve(bounces=2, checkpoint=ckpt, threads=1)
    assert ckpt.exists()
    resumed = scene.solve(bounces=5, resume=ckpt, threads=1)
    straight = scene.solve(bounces=5, threads=1)
    assert resumed.bounces == 5
    assert np.array_equal(resumed.radiosity, straight.radiosity)


def test_other_python_threads_run_during_a_solve() -> None:
    count = 0
    done = threading.Event()

    def counter() -> None:
        nonlocal count
        while not done.is_set():
            count += 1
            time.sleep(0.001)

    t = threading.Thread(target=counter)
    t.start()
    try:
        started = time.monotonic()
        before = count
        voxrad.load("cornell").solve(resolution=40, directions=1000, bounces=3)
        seconds = time.monotonic() - started
        during = count - before
    finally:
        done.set()
        t.join()
    # The counter ticks about every millisecond; a held GIL would stop it dead.
    assert seconds > 0.3, "the solve was too short to show anything"
    assert during > 50 * seconds, (during, seconds)


def test_a_cancel_token_stops_a_solve_from_another_thread() -> None:
    token = voxrad.CancelToken()
    timer = threading.Timer(1.0, token.cancel)
    timer.start()
    started = time.monotonic()
    with pytest.raises(voxrad.Cancelled):
        long_scene().solve(cancel=token)
    elapsed = time.monotonic() - started
    timer.join()
    assert token.cancelled
    assert elapsed < 10, elapsed
    # A cancelled token stops a new solve at once.
    with pytest.raises(voxrad.Cancelled):
        voxrad.load("plates").solve(cancel=token)


@pytest.mark.skipif(threading.current_thread() is not threading.main_thread(), reason="signals")
def test_ctrl_c_raises_keyboard_interrupt_with_nothing_half_written(tmp_path: pathlib.Path) -> None:
    ckpt = tmp_path / "run.ckpt"
    sent: list[float] = []

    def ctrl_c_after_the_first_bounce(bounce: int, fraction: float) -> None:
        # SIGINT as the terminal sends it, once a checkpoint has been written.
        if bounce >= 1 and not sent:
            sent.append(time.monotonic())
            os.kill(os.getpid(), signal.SIGINT)

    scene = voxrad.load("cornell", resolution=48, directions=2000)
    with pytest.raises(KeyboardInterrupt):
        scene.solve(bounces=200, checkpoint=ckpt, progress=ctrl_c_after_the_first_bounce)
    stopped = time.monotonic()
    assert sent and stopped - sent[0] < 5, "stopped within a pass"
    # Only whole checkpoints (written aside and renamed), no temporary files left.
    assert [p.name for p in tmp_path.iterdir()] == ["run.ckpt"]
    # Whole and of this scene: read back, it names its bounces.
    with pytest.raises(ValueError, match="checkpoint holds") as e:
        scene.solve(bounces=0, resume=ckpt)
    held = int(str(e.value).split("checkpoint holds ")[1].split()[0])
    s = scene.solve(bounces=held, resume=ckpt)
    assert s.bounces == held >= 1 and np.isfinite(s.radiosity).all()


def rss_bytes() -> int:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")


@pytest.mark.skipif(not os.path.exists("/proc/self/statm"), reason="Linux's /proc")
def test_fifty_solves_do_not_leak() -> None:
    scene = voxrad.load("cornell", resolution=16, directions=60, bounces=2)

    def one() -> None:
        s = scene.solve()
        a = s.radiosity
        s.dense("irradiance")
        s.render(width=8, height=8, samples=1)
        assert a.shape[0] > 0

    for _ in range(10):
        one()
    before = rss_bytes()
    for _ in range(50):
        one()
    grown = rss_bytes() - before
    assert grown < 16 * 2**20, f"RSS grew by {grown / 2**20:.1f} MiB over 50 solves"


def test_later_directions_take_a_coarser_sphere_for_the_smooth_light() -> None:
    scene = voxrad.load("cornell", resolution=16, directions=300)
    full = scene.solve(bounces=4, threads=1)
    coarse = scene.solve(bounces=4, threads=1, later_directions=40)
    assert full.later_directions is None
    assert coarse.later_directions is not None
    assert 40 <= coarse.later_directions < coarse.directions == full.directions
    # Only the light reflected twice or more moved, a little.
    scale = float(full.radiosity.max())
    moved = float(np.abs(coarse.radiosity - full.radiosity).max())
    assert 0.0 < moved < 0.1 * scale
    with pytest.raises(ValueError, match="fewer than the directions"):
        scene.solve(bounces=2, later_directions=300)
    with pytest.raises(ValueError, match="later-directions"):
        scene.solve(bounces=2, later_directions=0)
