"""The examples in docstrings and in the README run and say what they show."""
import doctest
import re
from pathlib import Path

import numpy as np

import noisepaint
import noisepaint.baking
import noisepaint.charts
import noisepaint.colormaps
import noisepaint.fields
import noisepaint.meshio
import noisepaint.noise.gabor
import noisepaint.noise.layers
import noisepaint.paint.brush
import noisepaint.paramfields
import noisepaint.previews
import noisepaint.raycast
import noisepaint.samples
import noisepaint.surface

ROOT = Path(__file__).resolve().parent.parent


def test_docstring_examples():
    for module in (noisepaint, noisepaint.noise.gabor, noisepaint.surface, noisepaint.fields, noisepaint.baking,
                   noisepaint.colormaps, noisepaint.noise.layers, noisepaint.raycast, noisepaint.previews,
                   noisepaint.samples, noisepaint.paramfields, noisepaint.paint.brush, noisepaint.charts):
        result = doctest.testmod(module)
        assert result.attempted > 0 and result.failed == 0, module.__name__


def test_readme_python_example_runs(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # the example writes files
    text = (ROOT / "README.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, re.S)
    assert blocks, "README has a Python example"
    scope = {}
    exec(compile(blocks[0], "README.md", "exec"), scope)
    assert scope["surviving"].shape == (1000,)
    assert 0.0 < float(scope["surviving"].max()) < 1.0
    # the mesh part: surface and uv noise at the samples, finite and normalised
    for name in ("surf", "v"):
        values = scope[name]
        assert values.shape == (10_000,) and np.isfinite(values).all()
        assert abs(float(values.std()) - 1.0) < 0.15, name
    # the bake part: the arrays and the files
    result = scope["result"]
    assert result.value.shape == (256, 256) and len(result.levels) == 9
    assert (tmp_path / "noise.exr").stat().st_size > 0 and (tmp_path / "colour.png").stat().st_size > 0
