"""One rank of test_mpi.py's jobs, started by mpirun: MODE OUT_DIR.

Every rank solves the same small Cornell box sharing mpi4py's COMM_WORLD, but for the
modes in which rank 1 goes wrong, and writes what it got into OUT_DIR: its arrays
(`rank{r}.npz`) or its exception (`rank{r}.txt`). The modes `uninitialised`,
`funneled` and `null` are a job of one rank whose MPI or communicator cannot share a
solve.
"""

import pathlib
import sys

import numpy as np

import mpi4py  # type: ignore[import-not-found,unused-ignore]
import voxrad

mode, out = sys.argv[1], pathlib.Path(sys.argv[2])
# Refusals, on one rank: MPI left uninitialised, or a thread level too low.
if mode == "uninitialised":
    mpi4py.rc.initialize = False
elif mode == "funneled":
    mpi4py.rc.thread_level = "funneled"
from mpi4py import MPI  # type: ignore[import-not-found,unused-ignore]  # noqa: E402

comm = MPI.COMM_WORLD if mode != "null" else MPI.COMM_NULL
rank: int = 0 if mode in ["uninitialised", "null"] else comm.Get_rank()
scene = voxrad.load("cornell", resolution=32, directions=200, bounces=3)
args: dict[str, object] = {"threads": 1}
if rank == 1:
    if mode == "bad-argument":  # refused before the pipeline
        args["resolution"] = 0
    elif mode == "bad-early":  # refused by the pipeline before its agreement
        args["ao_distance"] = 1.0
    elif mode == "too-big":  # refused by the pipeline's checks, at its agreement
        args["max_voxels"] = 10
    elif mode == "differ":  # another scene: refused by fingerprint
        args["resolution"] = 24
    elif mode == "fail-mid-solve":  # past the agreement: the job is aborted

        def stop(bounce: int, fraction: float) -> None:
            if fraction > 0.0:
                raise KeyError("rank 1 stops mid-solve")

        args["progress"] = stop
if mode == "fail-mid-solve":
    args["bounces"] = 40
try:
    solution = scene.solve(comm=comm, **args)  # type: ignore[arg-type]
except Exception as e:
    (out / f"rank{rank}.txt").write_text(f"{type(e).__name__}: {e}")
else:
    np.savez(out / f"rank{rank}.npz", radiosity=solution.radiosity, irradiance=solution.irradiance)
