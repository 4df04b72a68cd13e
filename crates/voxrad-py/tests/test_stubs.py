"""The type stubs match the native module (stubtest), and the examples and these tests
type-check against them (mypy --strict)."""

import pathlib
import subprocess
import sys


HERE = pathlib.Path(__file__).resolve().parent
EXAMPLES = HERE.parent / "examples"


def run(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", *args], capture_output=True, text=True, cwd=HERE)


def test_the_stubs_match_the_module() -> None:
    done = run("mypy.stubtest", "voxrad")
    assert done.returncode == 0, done.stdout + done.stderr


def test_examples_and_tests_type_check_strictly() -> None:
    done = run("mypy", "--strict", str(HERE), str(EXAMPLES))
    assert done.returncode == 0, done.stdout + done.stderr
