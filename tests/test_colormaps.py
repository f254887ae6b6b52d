"""Colour-map tables: made once, cached on disk, the same values either way."""
import numpy as np
import pytest

from noisepaint import colormaps


@pytest.fixture(autouse=True)
def private_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("NOISEPAINT_CACHE", str(tmp_path / "cache"))
    colormaps._table.cache_clear()
    yield
    colormaps._table.cache_clear()


@pytest.mark.parametrize("name", ["YlOrBr_r", "threshold"])
def test_cached_table_is_the_computed_one(tmp_path, name):
    first = colormaps._table(name)
    files = list((tmp_path / "cache").glob("colormap-*.npy"))
    assert len(files) == 1
    colormaps._table.cache_clear()
    again = colormaps._table(name)  # read from the file
    assert np.array_equal(again, first) and np.array_equal(colormaps._make_table(name), first)


def test_damaged_or_unwritable_cache_still_gives_the_table(tmp_path, monkeypatch):
    ref = colormaps._make_table("bands")
    colormaps._table("bands")
    (path,) = (tmp_path / "cache").glob("colormap-*.npy")
    path.write_bytes(b"not a table")
    colormaps._table.cache_clear()
    assert np.array_equal(colormaps._table("bands"), ref)
    blocker = tmp_path / "file"
    blocker.write_text("")
    monkeypatch.setenv("NOISEPAINT_CACHE", str(blocker / "sub"))  # a folder under a file
    colormaps._table.cache_clear()
    with pytest.warns(RuntimeWarning, match="colour-map cache .* is not writable"):
        assert np.array_equal(colormaps._table("bands"), ref)


def test_unknown_map_names_are_refused():
    with pytest.raises(ValueError, match="unknown colour map 'nope'"):
        colormaps.apply(np.zeros(3), cmap="nope")


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_fast_lookup_is_the_reference(dtype):
    """The C++ lookup against the NumPy one, on random values and the edge cases: NaN, ±inf,
    values beyond the table, surviving variance NaN, above 1 and below 0."""
    rng = np.random.default_rng(3)
    v = (rng.standard_normal(200_000) * 3).astype(dtype)
    s = rng.random(200_000).astype(dtype)
    v[:10] = [np.nan, np.inf, -np.inf, 7, -7, 0, 2.5, -2.5, 6, -6]
    s[:5] = [np.nan, 2, -1, 0, 1]
    for cmap in ("threshold", "bands", "YlOrBr_r"):
        for var in (s, None):
            fast, slow = colormaps.apply(v, var, cmap), colormaps.apply_reference(v, var, cmap)
            assert fast.shape == slow.shape == (len(v), 3)
            assert np.array_equal(np.isnan(fast), np.isnan(slow)) and np.isnan(fast[0]).all()
            assert np.nanmax(np.abs(fast - slow)) < 1e-6, cmap  # float32 rounding of the output
    image = rng.standard_normal((7, 5))  # shapes are kept
    assert colormaps.apply(image, cmap="gray").shape == (7, 5, 3)
