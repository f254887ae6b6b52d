"""The comparison of solid, surface, uv and triplanar noise: the physics in its numbers, the
report against its schema, the figure and the command.

Thresholds come from measurements on the bundled meshes (one layer of 64 cycles per bounding-box
diagonal, one octave, seeds 0 and 1; the figures in brackets are the ranges seen): each sits
where the modes' ranges are well apart, so a mode that behaved like another would fail.
"""
import json

import numpy as np
import pytest

import noisepaint as nzp
from noisepaint import cli, compare
from noisepaint.data import bundled_mesh


@pytest.fixture(scope="module")
def meshes():
    out = {}
    for name in ("capsule_uv", "vase", "sphere"):
        s = nzp.load_surface(bundled_mesh(name))
        out[name] = s if s.has_uvs else s.with_atlas(resolution=512)
    return out


def layer(isotropy):
    return nzp.Layers.single(frequency=64.0, isotropy=isotropy, units="diagonal")


@pytest.fixture(scope="module")
def isotropic(meshes):
    return {name: compare.measure(s, layer(1.0)) for name, s in meshes.items()}


@pytest.fixture(scope="module")
def aligned(meshes):
    return {name: compare.measure(s, layer(0.0), direction=(0.0, 1.0, 0.0)) for name, s in meshes.items()}


def test_sliced_solid_noise_leaks_low_frequencies_surface_noise_is_band_pass(isotropic):
    """Slice-projection: a plane through isotropic 3D noise sees a disk, about 14 % of the power
    below F0/2 at one octave (0.12-0.13 measured); surface and compensated uv noise keep the ring
    (0.004-0.009), and peak near F0 (0.94-0.98)."""
    for name, r in isotropic.items():
        m = r["modes"]
        assert 0.08 < m["solid"]["low_band_fraction"] < 0.2, name
        for mode in ("surface", "uv"):
            assert m[mode]["low_band_fraction"] < 0.02, (name, mode)
            assert abs(m[mode]["peak_frequency"] - 1.0) < 0.1, (name, mode)
        assert m["solid"]["peak_frequency"] < 0.85, name  # the disk pulls the peak down (0.75-0.78)


def test_surface_noise_follows_the_field_solid_and_projections_do_not(aligned):
    """Anisotropic kernels along the field (the capsule's and vase's axis): surface and
    compensated uv noise's lobes lie within a few degrees of it (1.7-4.4°); solid noise's fixed
    3D direction, plain uv noise's uv axes and triplanar's fixed plane angles do not (38-87°)."""
    for name, r in aligned.items():
        m = r["modes"]
        assert m["surface"]["lobe_angle_error_deg"] < 6 and m["uv"]["lobe_angle_error_deg"] < 6, name
        for mode in ("solid", "uv-uncompensated", "triplanar"):
            assert m[mode]["lobe_angle_error_deg"] > 25, (name, mode)


def test_plain_uv_noise_spreads_with_the_atlas_and_triplanar_smears(isotropic):
    """Over the surface, the local frequency of plain uv noise varies with the atlas's
    distortion (spread 0.039-0.069 on the vase's and sphere's atlases, against 0.022-0.027
    compensated); triplanar's blend zones mix foreshortened copies (0.054-0.066 against surface
    noise's 0.018-0.026) and pull its peak below surface noise's (0.84-0.90)."""
    for name in ("vase", "sphere"):
        m = isotropic[name]["modes"]
        assert m["uv-uncompensated"]["peak_frequency_spread"] > 1.4 * m["uv"]["peak_frequency_spread"], name
    for name, r in isotropic.items():
        m = r["modes"]
        assert m["triplanar"]["peak_frequency_spread"] > 1.8 * m["surface"]["peak_frequency_spread"], name
        assert m["triplanar"]["peak_frequency"] < m["surface"]["peak_frequency"] - 0.03, name


def test_uv_noise_jumps_at_seams_the_3d_modes_do_not(isotropic):
    """At uv seams both sides are one surface point: modes that read only position and normal
    give the same value (a jump of 0); uv noise reads each side's uv and jumps as much as two
    independent values (about sqrt 2 = 1.41 sd; 1.30-1.50 measured)."""
    for name, r in isotropic.items():
        m = r["modes"]
        for mode in ("solid", "surface", "triplanar"):
            assert m[mode]["seam_jump"] < 1e-5, (name, mode)
        for mode in ("uv", "uv-uncompensated"):
            assert m[mode]["seam_jump"] > 1.0, (name, mode)


def test_the_report_validates_against_its_schema(isotropic, aligned):
    jsonschema = pytest.importorskip("jsonschema")
    for r in list(isotropic.values()) + list(aligned.values()):
        jsonschema.validate(json.loads(json.dumps(r)), compare.SCHEMA)
    assert isotropic["vase"]["modes"]["surface"]["lobe_angle_error_deg"] is None
    broken = json.loads(json.dumps(isotropic["vase"]))
    del broken["modes"]["solid"]["peak_frequency"]
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate(broken, compare.SCHEMA)
    broken["modes"]["other"] = broken["modes"].pop("solid")
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate(broken, compare.SCHEMA)


def test_the_command_writes_a_readable_figure_and_its_report(tmp_path, capsys, monkeypatch):
    from PIL import Image

    monkeypatch.setenv("NOISEPAINT_CACHE", str(tmp_path / "cache"))
    png, report = tmp_path / "c.png", tmp_path / "c.json"
    assert cli.main(["compare", "capsule_uv", "-o", str(png), "--report", str(report), "--modes", "solid,surface,uv",
                     "--isotropy", "0", "--direction", "0,1,0", "-q"]) == 0
    out = capsys.readouterr().out
    assert "compared solid, surface, uv on capsule_uv" in out and "lobe" in out
    w, h = Image.open(png).size
    assert w >= 900 and h >= 900  # three previews wide, at 100 dpi
    data = json.loads(report.read_text())
    assert list(data["modes"]) == ["solid", "surface", "uv"] and data["patches"] >= 20
    assert data["frequency"] == pytest.approx(64.0 / nzp.load_surface(bundled_mesh("capsule_uv")).diagonal)


def test_the_figure_labels_its_axes_with_units(meshes):
    s = meshes["sphere"]
    r, where = compare.measure(s, layer(1.0), ("solid", "surface"), return_patches=True)
    fig = compare.figure(s, layer(1.0), r, where, width=96, height=80)
    plots = [ax for ax in fig.axes if ax.lines]
    assert len(plots) == 1
    assert "F0" in plots[0].get_xlabel() and "cycles per unit" in plots[0].get_xlabel()
    assert plots[0].get_ylabel() and len(plots[0].lines) >= 2
    assert sum(1 for ax in fig.axes if ax.images) == 4  # two modes, overview and close-up


def test_bad_requests_get_one_line_and_write_nothing(tmp_path, capsys):
    png = tmp_path / "c.png"
    assert cli.main(["compare", "sphere", "-o", str(png), "--modes", "solid,marble"]) == 2
    assert "--modes" in capsys.readouterr().err
    assert cli.main(["compare", "sphere", "-o", str(tmp_path / "c.jpg")]) == 2
    assert "png" in capsys.readouterr().err
    # features as large as the torus's tube: no patch lies flat
    assert cli.main(["compare", "torus", "-o", str(png), "--frequency", "4", "--modes", "solid", "-q"]) == 2
    assert "no tangent patch" in capsys.readouterr().err
    assert not png.exists()
    with pytest.raises(ValueError, match="modes must be among"):
        compare.measure(nzp.load_surface(bundled_mesh("sphere")), layer(1.0), ("marble",))
