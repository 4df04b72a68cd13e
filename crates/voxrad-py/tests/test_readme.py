"""The README's Python example runs as printed (in a scratch folder: it writes a file)."""

import os
import pathlib
import re

import pytest

README = pathlib.Path(__file__).resolve().parents[3] / "README.md"


def test_the_readmes_example_runs(tmp_path: pathlib.Path, monkeypatch: pytest.MonkeyPatch) -> None:
    text = README.read_text()
    section = text[text.index("## Python") :]
    example = re.search(r"```python\n(.*?)```", section, re.S)
    assert example is not None, "README's Python section has a python block"
    code = example.group(1)
    assert len([line for line in code.splitlines() if line.strip()]) <= 5, "five lines"
    monkeypatch.chdir(tmp_path)
    exec(compile(code, str(README), "exec"), {})
    assert (tmp_path / "cornell.glb").stat().st_size > 0
    assert os.listdir(tmp_path) == ["cornell.glb"]
