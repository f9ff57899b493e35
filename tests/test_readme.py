"""The README's Python example runs (with fewer steps), so the README stays true."""

import re
from pathlib import Path

README = Path(__file__).resolve().parents[1] / "README.md"


def test_readme_python_example_runs(tmp_path, monkeypatch):
    (block,) = re.findall(r"```python\n(.*?)```", README.read_text(), flags=re.S)
    shorter = block.replace("20_000", "300").replace("10_000", "300")
    assert shorter != block  # the step counts this test shortens are still there
    monkeypatch.chdir(tmp_path)
    exec(compile(shorter, str(README), "exec"), {})
    assert (tmp_path / "gcmsa_roundup_3v1.zip").exists()
