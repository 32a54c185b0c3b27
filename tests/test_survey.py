"""Survey catalogues through every command: column maps, calibration columns, RA/Dec outputs."""

import json
import re

import numpy as np
import pytest
import yaml
from astropy.coordinates import SkyCoord
from astropy.table import Table

from bayeswl.catalogue import read_catalogue
from bayeswl.cli import main
from bayeswl.errors import BayeswlInputError
from bayeswl.realdata.clusters import load_sky_frame
from bayeswl.realdata.sky import (
    COLUMN_MAP_KEYS,
    calibrate_shapes,
    parse_column_map,
    tangent_to_sky,
)

from .conftest import REPO

EXAMPLE = REPO / "examples/survey"


def test_calibration_inverts_the_survey_forward_model():
    rng = np.random.default_rng(5)
    n = 500
    e = 0.3 * (rng.normal(size=n) + 1j * rng.normal(size=n))
    w = rng.uniform(0.5, 2.0, n)
    r11, r22 = rng.normal(0.7, 0.1, n), rng.normal(0.65, 0.1, n)
    c1, c2 = rng.normal(1e-3, 1e-3, n), rng.normal(0, 1e-3, n)
    m = rng.normal(-0.02, 0.01, n)
    # the forward model with the weighted means written out independently
    wm = lambda v: np.sum(w * v) / np.sum(w)  # noqa: E731
    obs = (1 + wm(m)) * (wm(r11) * e.real + 1j * wm(r22) * e.imag) + (c1 + 1j * c2)
    back, response, info = calibrate_shapes(obs, m=m, c1=c1, c2=c2, R11=r11, R22=r22, weights=w)
    assert np.max(np.abs(back - e)) < 1e-14
    assert response == pytest.approx((1 + wm(m)) * (wm(r11) + wm(r22)) / 2, rel=1e-14)
    assert info["R11_mean"] == pytest.approx(wm(r11), rel=1e-14)
    # one number for the whole catalogue works like a constant column
    back, _, _ = calibrate_shapes((1 - 0.1) * e + 0.01, m=-0.1, c1=0.01)
    assert np.max(np.abs(back - e)) < 1e-14


def test_non_positive_response_is_one_line():
    with pytest.raises(BayeswlInputError, match=r"columns\.R11.*must be positive"):
        calibrate_shapes(np.zeros(3, complex), R11=np.array([0.0, 0.0, 0.0]))


def test_unknown_column_map_key_lists_the_allowed_keys(tmp_path):
    with pytest.raises(BayeswlInputError) as err:
        parse_column_map({"ra": "RA", "shear_m": "M"}, source="map.yaml")
    msg = str(err.value)
    assert "\n" not in msg and "map.yaml: columns.shear_m: unknown key" in msg
    assert all(k in msg for k in COLUMN_MAP_KEYS)
    assert "pydantic" not in msg
    with pytest.raises(BayeswlInputError, match=r"columns\.e2_sign"):
        parse_column_map({"e2_sign": 2}, source="map.yaml")


def test_shipped_example_is_what_the_simulator_makes(tmp_path):
    from bayeswl.realdata.survey_example import make_survey_example

    make_survey_example(tmp_path)
    a, b = Table.read(EXAMPLE / "survey.fits"), Table.read(tmp_path / "survey.fits")
    assert a.colnames == b.colnames
    for c in a.colnames:
        assert np.array_equal(np.asarray(a[c]), np.asarray(b[c])), c
    for f in ("columns.yaml", "truth.yaml"):
        assert (EXAMPLE / f).read_text() == (tmp_path / f).read_text()


def test_example_reads_back_to_the_simulated_catalogue():
    """Calibration undone and projection inverted: the simulator's own shapes and positions."""
    from bayeswl.config import load_field
    from bayeswl.simulate import simulate

    t = read_catalogue(EXAMPLE / "survey.fits", sky=load_sky_frame(EXAMPLE / "columns.yaml"))
    s = simulate(load_field(REPO / "runs/fields/baseline.yaml"), 0, seed=2026)
    assert len(t) == len(s)
    assert np.max(np.abs(t["x"] - s["x"])) < 1e-6 and np.max(np.abs(t["y"] - s["y"])) < 1e-6
    assert np.max(np.abs(t["e1"] - s["e1"])) < 1e-12 and np.max(np.abs(t["e2"] - s["e2"])) < 1e-12
    # weights 1/(R σ)²: the per-galaxy error of the calibrated shapes is σ_int
    assert np.allclose(t["sigma_total"], 0.3, rtol=1e-12)
    assert t.meta["calibration"]["m_mean"] == -0.015


def test_sky_catalogue_without_a_column_map_says_how(tmp_path):
    with pytest.raises(BayeswlInputError, match=r"x: missing column; it has sky columns \(RA, DEC"):
        read_catalogue(EXAMPLE / "survey.fits")


def test_centre_and_cluster_file(tmp_path):
    frame = load_sky_frame(EXAMPLE / "columns.yaml", centre="150.2, 2.3")
    assert frame.centre.ra.deg == pytest.approx(150.2)
    frame = load_sky_frame(EXAMPLE / "columns.yaml", centre="10h00m24s +2d12m00s")
    assert frame.centre.ra.deg == pytest.approx(150.1) and frame.centre.dec.deg == pytest.approx(
        2.2
    )
    with pytest.raises(BayeswlInputError, match="--centre: expected a sky position"):
        load_sky_frame(EXAMPLE / "columns.yaml", centre="north")
    no_centre = tmp_path / "map.yaml"
    no_centre.write_text(yaml.safe_dump({"columns": {"ra": "RA"}}))
    with pytest.raises(BayeswlInputError, match="needs a centre"):
        load_sky_frame(no_centre)
    for extra, fragment in (
        ({"colour": "red"}, "map.yaml: colour: unknown key (allowed: columns, centre,"),
        ({"z_lens": 12}, "map.yaml: z_lens: must lie in (0, 10)"),
        ({"field_size": "3 kg"}, "map.yaml: field_size"),
    ):
        no_centre.write_text(
            yaml.safe_dump({"columns": {"ra": "RA"}, "centre": "150.2, 2.3"} | extra)
        )
        with pytest.raises(BayeswlInputError, match=re.escape(fragment)) as exc:
            load_sky_frame(no_centre)
        assert "\n" not in str(exc.value)
    clusters = tmp_path / "clusters.yaml"
    cols = yaml.safe_load((EXAMPLE / "columns.yaml").read_text())
    clusters.write_text(
        yaml.safe_dump(
            {
                "clusters": [
                    {
                        "name": "ex",
                        "catalogue": str(EXAMPLE / "survey.fits"),
                        "columns": cols["columns"],
                        "centre": cols["centre"],
                        "peaks": {"main": cols["centre"]},
                    }
                ]
            }  # fmt: skip
        )
    )
    frame = load_sky_frame(clusters, catalogue=EXAMPLE / "survey.fits")
    assert frame.columns.R11 == "R11" and frame.centre.dec.deg == pytest.approx(2.2)
    with pytest.raises(BayeswlInputError, match="name one cluster with --cluster"):
        load_sky_frame(clusters, cluster="other")


def test_fit_summary_and_plot_field_of_a_survey_catalogue(tmp_path, capsys):
    model = yaml.safe_load((REPO / "models/nfw_main.yaml").read_text())
    model["sampler"] = {"nlive": 40, "walks": 10, "queue_size": 10}
    mpath = tmp_path / "m.yaml"
    mpath.write_text(yaml.safe_dump(model))
    out = tmp_path / "r.h5"
    sky = ["--columns", str(EXAMPLE / "columns.yaml")]
    assert main(["fit", str(EXAMPLE / "survey.fits"), "--model", str(mpath), "--out", str(out),
                 "--quiet", *sky]) == 0  # fmt: skip
    from bayeswl.results import load_result

    res = load_result(out)
    assert res.sky is not None and res.sky["halos"] == ["main"]
    # RA/Dec of each estimate = the projection of its (x, y), computed here independently
    centre = SkyCoord(150.1, 2.2, unit="deg")
    j = res.sky["estimators"].index("mean")
    ra, dec = tangent_to_sky([res.estimate("main.x", "mean")], [res.estimate("main.y", "mean")],
                             centre)  # fmt: skip
    assert res.sky["ra"][0][j] == pytest.approx(ra[0], abs=1e-12)
    assert res.sky["dec"][0][j] == pytest.approx(dec[0], abs=1e-12)
    assert json.loads(res.sky["calibration_json"])["m_mean"] == -0.015
    cat = read_catalogue(EXAMPLE / "survey.fits", sky=load_sky_frame(EXAMPLE / "columns.yaml"))
    dt = res.to_arviz(catalogue=cat)
    assert dt["observed_data"]["e1"].shape == (len(cat),)
    assert dt.attrs["sky_centre_deg"] == [150.1, 2.2]
    capsys.readouterr()
    assert main(["summary", str(out), "--json"]) == 0
    s = json.loads(capsys.readouterr().out)
    assert s["sky"]["halos"]["main"]["mean"]["ra"] == pytest.approx(ra[0], abs=1e-12)
    # within 30″ of the true centre (the fit's 68% error is ~1″)
    assert abs(s["sky"]["halos"]["main"]["mean"]["dec"] - 2.2) * 3600 < 30
    png = tmp_path / "field.png"
    assert main(["plot-field", str(EXAMPLE / "survey.fits"), "--out", str(png), "--result",
                 str(out), *sky]) == 0  # fmt: skip
    assert png.stat().st_size > 0 and png.with_suffix(".pdf").stat().st_size > 0
    # the one-fit report: masses in 1e14 M_sun, RA/Dec rows, settings, corner plot as PNG + PDF
    rep_dir = tmp_path / "report"
    assert main(["report", str(out), "--out", str(rep_dir)]) == 0
    rep = json.loads((rep_dir / "report.json").read_text())
    m200 = next(r for r in rep["parameters"] if r["parameter"].startswith("main.m200"))
    assert m200["parameter"] == "main.m200 [10¹⁴ M☉]"
    assert m200["mean"] == pytest.approx(res.estimate("main.m200", "mean") / 1e14)
    row = next(r for r in rep["sky"] if r["estimator"] == "mean")
    assert row["ra_deg"] == pytest.approx(ra[0], abs=1e-12)
    assert "form exact" in rep["settings"]["nfw_main: likelihood"]
    assert (rep_dir / "corner.pdf").read_bytes()[:5] == b"%PDF-"
    md = (rep_dir / "report.md").read_text()
    assert "Positions on the sky" in md
    # the report states what changed a number, and its captions say what is drawn
    st = rep["settings"]
    assert st["lens redshift z_lens"] == "0.6 (from the model file)"
    assert st["shapes"].startswith("chi in the catalogue (fitted in chi: σ_int and the errors")
    assert st["shape errors"].startswith(
        "per-galaxy σ_total = 1/√w from the weights (WEIGHT): measurement noise √(σ_total² − "
        "σ_int²) with σ_int = 0.3"
    )
    assert "m_mean -0.015" in st["survey calibration"]
    assert row["sigma_west_arcsec"] == pytest.approx(
        res.estimates["std"][res.param_names.index("main.x")]
    )
    assert "truth in red" not in md and (rep_dir / "shear_profile.png").exists()
    assert rep["vs_no_lens"]["ln_b"] > 10 and "Detection: against the no-lens model" in md
    assert main(["report", str(out)]) == 0  # default folder beside the result
    assert (tmp_path / "r_report" / "report.md").exists()


def test_sky_options_need_a_column_map(tmp_path, capsys):
    rc = main(["fit", str(EXAMPLE / "survey.fits"), "--model", str(REPO / "models/nfw_main.yaml"),
               "--out", str(tmp_path / "r.h5"), "--centre", "150,2"])  # fmt: skip
    assert rc == 2 and "--centre: only with --columns" in capsys.readouterr().err


def test_lens_redshift_given_with_the_data_replaces_the_model_s(tmp_path, capsys):
    """z_lens in the column map (or --z-lens) replaces the model's with one line saying so, and
    the fit's stored model says which it used; a simulated catalogue made for another z_lens
    is still refused."""
    model = yaml.safe_load((REPO / "models/nfw_main.yaml").read_text())
    model["sampler"] = {"nlive": 30, "walks": 10, "queue_size": 10}
    mpath = tmp_path / "m.yaml"
    mpath.write_text(yaml.safe_dump(model))
    cols = yaml.safe_load((EXAMPLE / "columns.yaml").read_text())
    cols["z_lens"] = 0.3
    cpath = tmp_path / "columns.yaml"
    cpath.write_text(yaml.safe_dump(cols))
    out = tmp_path / "r.h5"
    fit = ["fit", str(EXAMPLE / "survey.fits"), "--model", str(mpath), "--out", str(out), "--quiet"]
    assert main([*fit, "--columns", str(cpath)]) == 0
    err = capsys.readouterr().err
    assert f"z_lens = 0.3 from {cpath} (the model file says 0.6)" in err
    from bayeswl.results import load_result

    assert yaml.safe_load(load_result(out).provenance["model_yaml"])["z_lens"] == 0.3
    assert main([*fit, "--columns", str(cpath), "--z-lens", "0.45"]) == 0
    assert "z_lens = 0.45 from --z-lens" in capsys.readouterr().err
    assert yaml.safe_load(load_result(out).provenance["model_yaml"])["z_lens"] == 0.45
    from bayeswl.catalogue import write_catalogue
    from bayeswl.config import load_field
    from bayeswl.simulate import simulate

    write_catalogue(simulate(load_field(REPO / "runs/fields/baseline.yaml"), 0), tmp_path / "c.h5")
    rc = main(["fit", str(tmp_path / "c.h5"), "--model", str(mpath), "--out", str(out),
               "--z-lens", "0.3", "--quiet"])  # fmt: skip
    assert rc == 2 and "the catalogue was made for z_lens = 0.6" in capsys.readouterr().err


def test_position_prior_at_ra_dec_for_a_survey_fit(tmp_path, capsys):
    """position: circle(ra=, dec=, r=) is taken about the survey catalogue's centre (x west, y
    north); the stored model holds the tangent-plane circle; without --columns it is refused."""
    from bayeswl.realdata.sky import sky_to_tangent

    model = yaml.safe_load((REPO / "models/nfw_main.yaml").read_text())
    del model["halos"]["main"]["x"], model["halos"]["main"]["y"]
    model["halos"]["main"]["position"] = "circle(ra=150.1005, dec=2.2002, r=0.5 arcmin)"
    model["sampler"] = {"nlive": 30, "walks": 10, "queue_size": 10}
    mpath = tmp_path / "m.yaml"
    mpath.write_text(yaml.safe_dump(model))
    out = tmp_path / "r.h5"
    fit = ["fit", str(EXAMPLE / "survey.fits"), "--model", str(mpath), "--out", str(out), "--quiet"]
    assert main([*fit, "--columns", str(EXAMPLE / "columns.yaml")]) == 0
    from bayeswl.results import load_result

    stored = yaml.safe_load(load_result(out).provenance["model_yaml"])["halos"]["main"]["position"]
    x, y = sky_to_tangent([150.1005], [2.2002], SkyCoord(150.1, 2.2, unit="deg"))
    assert stored == f"circle({float(x[0])!r}, {float(y[0])!r}, 30.0)"
    assert x[0] < 0 < y[0]  # east of the centre is negative x (x is west), north positive y
    from bayeswl.config import load_model

    says = "halos.main.position: a prior at RA/Dec is converted about a survey catalogue's centre"
    with pytest.raises(BayeswlInputError, match=says):
        load_model(mpath)  # a model without a survey catalogue to take it about


def test_position_error_ellipse_has_the_astronomers_position_angle():
    """Samples with a known covariance: the ellipse's semi-axes are the square roots of its
    eigenvalues and the PA is measured from north through east (x is west)."""
    from bayeswl.report.fit_report import error_ellipse
    from bayeswl.results import FitResult

    rng = np.random.default_rng(3)
    n = 200_000
    for a, b, pa in ((2.0, 1.0, 90.0), (3.0, 0.5, 45.0), (1.5, 1.0, 150.0)):
        t = np.radians(pa)
        major = np.array([-np.sin(t), np.cos(t)])  # (west, north) of a PA east of north
        minor = np.array([np.cos(t), np.sin(t)])
        xy = rng.normal(size=(n, 1)) * a * major + rng.normal(size=(n, 1)) * b * minor
        res = FitResult({}, ["h.x", "h.y"], {"params": xy, "logwt": np.zeros(n)}, {},
                        np.full(2, np.nan))  # fmt: skip
        e = error_ellipse(res, "h")
        assert e["a_arcsec"] == pytest.approx(a, rel=0.01)
        assert e["b_arcsec"] == pytest.approx(b, rel=0.01)
        assert e["pa_deg"] == pytest.approx(pa, abs=0.5)
