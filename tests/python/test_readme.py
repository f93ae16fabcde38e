"""The README's Python snippet runs as written (from the source folder, as the README says)."""
import os
import re

import dcoupling


def readme_snippet(source_dir):
    text = (source_dir / "README.md").read_text()
    section = text[text.index("\n## Python\n"):]
    return re.search(r"```python\n(.*?)```", section, re.S).group(1)


def test_the_readme_python_snippet_runs(source_dir, monkeypatch):
    code = readme_snippet(source_dir)
    assert "dcoupling.sweep(" in code and "dcoupling.locate(" in code  # the snippet found is the API tour
    monkeypatch.chdir(source_dir)  # its paths are the source folder's (examples/, data/)
    names = {}
    exec(compile(code, "README.md", "exec"), names)
    # What it computes is what it says.
    assert names["X"].shape == (2,) and abs(names["X"] - [1.0, 0.5]).max() < 1e-9
    assert set(names["roa"]) >= {"noise.magnitude", "converged", "diverged"}
    assert len(names["positions"]["x"]) > 100 and names["surveyed"]["x"].shape == (8,)
    assert names["W"] < names["r"].metric[0]
