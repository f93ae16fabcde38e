"""The examples in examples/python run and write their figures."""
import os
import subprocess
import sys

import pytest

import dcoupling

PACKAGE_PARENT = os.path.dirname(os.path.dirname(os.path.abspath(dcoupling.__file__)))


@pytest.mark.parametrize("script", ["formation_plot.py", "sweep.py", "survey_track.py"])
def test_example_writes_a_png(source_dir, tmp_path, script):
    pytest.importorskip("matplotlib")
    out = tmp_path / "figure.png"
    args = [sys.executable, str(source_dir / "examples" / "python" / script)]
    args += [str(source_dir / "examples" / "formation.yaml"), str(out)] if script == "formation_plot.py" else [str(out)]
    done = subprocess.run(args, capture_output=True, text=True, cwd=tmp_path, env=dict(os.environ, MPLBACKEND="Agg", PYTHONPATH=PACKAGE_PARENT))
    assert done.returncode == 0, done.stderr
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and out.stat().st_size > 10_000
    assert "wrote" in done.stdout
