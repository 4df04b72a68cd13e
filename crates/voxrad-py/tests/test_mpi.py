"""Python under MPI: `mpirun -np N python script.py` with `Scene.solve(comm=MPI.COMM_WORLD)`
gives every rank the one-process solution to float rounding (the claim of the CLI's
cluster mode, docs/cluster.md), the same bits on every rank; a rank whose arguments or
scene fail makes every rank raise, and one failing mid-solve ends the job, never a hang.

The jobs need mpi4py, mpirun and a package built with the `mpi` feature; without them
these tests are skipped, saying so, unless VOXRAD_REQUIRE_MPI=1 (CI) makes that a
failure. Without the feature, `comm=` is refused (tested here too).
"""

import importlib.util
import os
import pathlib
import shutil
import signal
import subprocess
import sys

import numpy as np
import pytest

import voxrad

HERE = pathlib.Path(__file__).resolve().parent
WORKER = HERE / "mpi_solve.py"
# No job may hang: one past this is killed and fails its test.
LIMIT = 120


def built_with_mpi() -> bool:
    """Whether this voxrad can share a solve: with the feature a non-communicator is a
    TypeError; without it `comm=` is refused as a RuntimeError."""
    scene = voxrad.load("plates", resolution=4, directions=10, bounces=0)
    try:
        scene.solve(comm=object())
    except TypeError:
        return True
    except RuntimeError:
        return False
    raise AssertionError("solve(comm=object()) did not raise")


def need_jobs() -> None:
    """Skip (or fail, under VOXRAD_REQUIRE_MPI=1) unless MPI jobs can run."""
    missing = []
    if importlib.util.find_spec("mpi4py") is None:
        missing.append("mpi4py (pip install mpi4py)")
    if shutil.which("mpirun") is None:
        missing.append("mpirun (OpenMPI)")
    if not built_with_mpi():
        missing.append("the package's mpi feature (docs/cluster.md)")
    if missing:
        why = "Python under MPI needs " + ", ".join(missing)
        if os.environ.get("VOXRAD_REQUIRE_MPI") == "1":
            pytest.fail(why + " (VOXRAD_REQUIRE_MPI=1)")
        pytest.skip(why)


def mpirun(np_: int, mode: str, out: pathlib.Path) -> subprocess.CompletedProcess[str]:
    """`mpirun -np N python mpi_solve.py MODE OUT`, killed (and failed) past LIMIT."""
    env = dict(
        os.environ,
        OMPI_ALLOW_RUN_AS_ROOT="1",
        OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1",
        # Containers often forbid the cross-memory attach of the shared-memory transport.
        OMPI_MCA_btl_vader_single_copy_mechanism="none",
    )
    cmd = ["mpirun", "-q", "--oversubscribe", "-np", str(np_)]
    cmd += [sys.executable, str(WORKER), mode, str(out)]
    # Its own session, so that a hung job's ranks are killed with it.
    job = subprocess.Popen(
        cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True
    )
    try:
        stdout, stderr = job.communicate(timeout=LIMIT)
    except subprocess.TimeoutExpired:
        os.killpg(job.pid, signal.SIGKILL)
        job.communicate()
        pytest.fail(f"mpirun -np {np_} {mode}: ran past {LIMIT} s (a hang)")
    return subprocess.CompletedProcess(cmd, job.returncode, stdout, stderr)


def one_process() -> voxrad.Solution:
    scene = voxrad.load("cornell", resolution=32, directions=200, bounces=3)
    return scene.solve(threads=1)


def close(a: np.ndarray, b: np.ndarray, what: str) -> None:
    """Equal to float rounding: within 1e-5 of the largest value (as tests/cluster.rs)."""
    assert a.shape == b.shape, what
    scale = max(float(np.abs(b).max()), 1e-30)
    worst = float(np.abs(a - b).max())
    assert worst <= 1e-5 * scale, f"{what}: differs by {worst} (largest value {scale})"


def test_comm_without_the_feature_is_refused() -> None:
    if built_with_mpi():
        pytest.skip("built with the mpi feature: comm= is accepted")
    scene = voxrad.load("plates", resolution=4, directions=10, bounces=0)
    with pytest.raises(RuntimeError, match="built without MPI"):
        scene.solve(comm=object())


def test_a_non_communicator_is_a_type_error() -> None:
    if not built_with_mpi():
        pytest.skip("built without the mpi feature")
    scene = voxrad.load("plates", resolution=4, directions=10, bounces=0)
    with pytest.raises(TypeError, match="expected an mpi4py"):
        scene.solve(comm="COMM_WORLD")


@pytest.mark.parametrize("ranks", [1, 2, 3])
def test_ranks_give_the_one_process_solution(ranks: int, tmp_path: pathlib.Path) -> None:
    need_jobs()
    done = mpirun(ranks, "solve", tmp_path)
    assert done.returncode == 0, done.stdout + done.stderr
    plain = one_process()
    first = np.load(tmp_path / "rank0.npz")
    for r in range(ranks):
        got = np.load(tmp_path / f"rank{r}.npz")
        for name in ["radiosity", "irradiance"]:
            close(got[name], getattr(plain, name), f"rank {r} of {ranks}: {name}")
            # One reduced copy is broadcast: every rank holds the same bits.
            assert np.array_equal(got[name], first[name]), f"rank {r} of {ranks}: {name}"


@pytest.mark.parametrize(
    ("mode", "raised", "others"),
    [
        ("bad-argument", "ValueError: --resolution", "ValueError: cluster: rank 1 failed"),
        ("bad-early", "ValueError: --ao-distance", "ValueError: cluster: rank 1 failed"),
        ("too-big", "ValueError: ", "ValueError: cluster: rank 1 failed"),
        ("differ", None, "ValueError: cluster: the voxel scene of rank 1 differs"),
    ],
)
def test_a_failing_rank_makes_every_rank_raise(
    mode: str, raised: str | None, others: str, tmp_path: pathlib.Path
) -> None:
    need_jobs()
    done = mpirun(3, mode, tmp_path)
    assert done.returncode == 0, done.stdout + done.stderr
    texts = [(tmp_path / f"rank{r}.txt").read_text() for r in range(3)]
    # Rank 1 raises its own error (when it has one of its own), the others one naming it.
    if raised is not None:
        assert texts[1].startswith(raised), texts[1]
        assert "cluster:" not in texts[1], texts[1]
    else:
        assert texts[1].startswith(others), texts[1]
    for r in [0, 2]:
        assert texts[r].startswith(others), texts[r]
    assert not list(tmp_path.glob("*.npz"))


@pytest.mark.parametrize(
    ("mode", "raised"),
    [
        ("uninitialised", "RuntimeError: comm: MPI is not initialised"),
        ("funneled", "RuntimeError: comm: MPI was initialised with the thread level Funneled"),
        ("null", "TypeError: comm: expected an mpi4py intra-communicator"),
    ],
)
def test_an_mpi_that_cannot_share_is_refused(mode: str, raised: str, tmp_path: pathlib.Path) -> None:
    need_jobs()
    done = mpirun(1, mode, tmp_path)
    assert done.returncode == 0, done.stdout + done.stderr
    text = (tmp_path / "rank0.txt").read_text()
    assert text.startswith(raised), text


def test_a_rank_failing_mid_solve_ends_the_job(tmp_path: pathlib.Path) -> None:
    need_jobs()
    done = mpirun(2, "fail-mid-solve", tmp_path)
    assert done.returncode != 0, done.stdout + done.stderr
    assert "error: rank 1: KeyError: 'rank 1 stops mid-solve'" in done.stderr, done.stderr
    assert not list(tmp_path.glob("rank*"))
