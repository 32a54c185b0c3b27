"""Real-data path: sky catalogues, conventions, projection round trip, clusters, bulleticity."""

import re
import warnings

import astropy.units as u
import numpy as np
import pytest
from astropy.coordinates import SkyCoord
from astropy.table import Table

from bayeswl.config import load_model
from bayeswl.errors import BayeswlInputError
from bayeswl.realdata.sky import (
    ColumnMap,
    DroppedRowsWarning,
    chi_to_epsilon,
    epsilon_to_chi,
    read_sky_catalogue,
    sky_to_tangent,
    tangent_to_sky,
)
from bayeswl.shipped import shipped

from .conftest import DATA, REPO

CENTRE = SkyCoord(150.1 * u.deg, -27.5 * u.deg)


@pytest.fixture(scope="module")
def simulated(tmp_path_factory):
    from bayeswl.config import load_field
    from bayeswl.simulate import simulate

    return simulate(load_field(REPO / "runs/fields/baseline.yaml"), 0)


def _sky_table(t, centre=CENTRE):
    ra, dec = tangent_to_sky(t["x"], t["y"], centre)
    return Table({"RA": ra, "DEC": dec, "E1": t["e1"], "E2": t["e2"]})


COLS = ColumnMap(ra="RA", dec="DEC", e1="E1", e2="E2")


def test_projection_round_trip_and_orientation():
    x = np.array([0.0, 10.0, 0.0, -50.0, 99.0])
    y = np.array([0.0, 0.0, 10.0, 30.0, -99.0])
    ra, dec = tangent_to_sky(x, y, CENTRE)
    # x points west (RA decreases), y north (Dec increases), x ≈ −Δα cos δ0 to first order
    assert ra[1] < ra[0] and dec[2] > dec[0]
    assert (ra[1] - ra[0]) * 3600 * np.cos(np.deg2rad(-27.5)) == pytest.approx(-10.0, rel=1e-6)
    xb, yb = sky_to_tangent(ra, dec, CENTRE)
    assert np.max(np.abs(xb - x)) < 1e-8 and np.max(np.abs(yb - y)) < 1e-8


@pytest.mark.parametrize("fmt", ["fits", "ecsv", "csv"])
def test_read_formats(simulated, tmp_path, fmt):
    path = tmp_path / f"cat.{fmt}"
    _sky_table(simulated).write(path)
    t = read_sky_catalogue(path, COLS, CENTRE)
    assert len(t) == len(simulated)
    assert np.max(np.abs(t["x"] - simulated["x"])) < 1e-6
    assert np.allclose(t["e1"], simulated["e1"]) and np.allclose(t["e2"], simulated["e2"])


def test_epsilon_and_flipped_e2_conventions(simulated, tmp_path):
    sky = _sky_table(simulated)
    chi = np.asarray(simulated["e1"]) + 1j * np.asarray(simulated["e2"])
    eps = chi_to_epsilon(chi)
    assert np.allclose(epsilon_to_chi(eps), chi, atol=1e-14)
    sky["E1"], sky["E2"] = eps.real, -eps.imag  # ε-type with the opposite e2 sign
    sky.write(tmp_path / "eps.fits")
    cols = ColumnMap(ra="RA", dec="DEC", e1="E1", e2="E2", ellipticity="epsilon", e2_sign=-1)
    t = read_sky_catalogue(tmp_path / "eps.fits", cols, CENTRE)
    assert np.allclose(t["e1"], chi.real, atol=1e-12) and np.allclose(t["e2"], chi.imag, atol=1e-12)


def test_bad_rows_dropped_and_counted(simulated, tmp_path):
    sky = _sky_table(simulated)
    sky["E1"][3] = np.nan
    sky["E1"][4], sky["E2"][4] = 0.9, 0.9  # |e| ≥ 1
    ra, dec = tangent_to_sky([150.0], [0.0], CENTRE)  # far outside the 200″ field
    sky["RA"][5], sky["DEC"][5] = ra[0], dec[0]
    sky["ERR"] = np.full(len(sky), 0.05)
    sky.write(tmp_path / "bad.fits")
    cols = ColumnMap(ra="RA", dec="DEC", e1="E1", e2="E2", sigma_e="ERR")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        t = read_sky_catalogue(tmp_path / "bad.fits", cols, CENTRE, field_size=200)
    said = [str(w.message) for w in caught]
    assert all(issubclass(w.category, DroppedRowsWarning) for w in caught), said  # no numpy noise
    assert said == [
        f"{tmp_path / 'bad.fits'}: dropped 1 of 889 rows: a non-finite position, shape or error",
        f"{tmp_path / 'bad.fits'}: dropped 1 of 889 rows: |e| >= 1 (as chi)",
        f"{tmp_path / 'bad.fits'}: dropped 1 of 889 rows: outside the field",
    ]
    assert len(t) == 886 and t.meta["dropped"] == {"non_finite": 1, "weight_le_0": 0,
                                                   "e_ge_1": 1, "outside": 1}  # fmt: skip
    assert np.all(t["sigma_e"] == 0.05)


def test_rows_by_cause_in_a_survey_catalogue(simulated, tmp_path):
    """ε shapes are tested against |ε| < 1 before conversion (|ε| = 1.3 is a |χ| of 0.97);
    weight 0 is its own cause; a -99 sentinel is refused unless declared; a bad z is only
    left out by a fit that uses z."""
    sky = _sky_table(simulated)
    eps = chi_to_epsilon(np.asarray(sky["E1"]) + 1j * np.asarray(sky["E2"]))
    sky["E1"], sky["E2"] = eps.real, eps.imag
    sky["E1"][:5], sky["E2"][:5] = 1.3, 0.0
    sky["W"] = np.full(len(sky), 400.0)
    sky["W"][5:7] = 0.0
    sky["Z"] = np.full(len(sky), 1.0)
    sky["Z"][7:10] = -99.0
    sky.write(tmp_path / "kids.fits")
    cols = ColumnMap(ra="RA", dec="DEC", e1="E1", e2="E2", ellipticity="epsilon", weight="W",
                     z="Z")  # fmt: skip
    says = r"columns.z: 3 rows hold -99, a missing-value sentinel\? Declare it \(columns.missing"
    with pytest.raises(BayeswlInputError, match=says):
        read_sky_catalogue(tmp_path / "kids.fits", cols, CENTRE)
    cols = ColumnMap(**{**cols.model_dump(), "missing": (-99.0,)})
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        t = read_sky_catalogue(tmp_path / "kids.fits", cols, CENTRE)
    assert any("3 rows without a usable z" in str(w.message) for w in caught)
    assert t.meta["dropped"] == {"non_finite": 0, "weight_le_0": 2, "e_ge_1": 5, "outside": 0}
    assert len(t) == len(sky) - 7 and int(np.isnan(t["z"]).sum()) == 3


def test_missing_column_is_one_line_error(simulated, tmp_path):
    _sky_table(simulated).write(tmp_path / "c.fits")
    with pytest.raises(
        BayeswlInputError,
        match=r"c\.fits: columns\.z: column map names a "
        r"missing column .*\(got 'ZPHOT'\)",
    ):
        read_sky_catalogue(
            tmp_path / "c.fits", ColumnMap(ra="RA", dec="DEC", e1="E1", e2="E2", z="ZPHOT"), CENTRE
        )


def test_per_galaxy_sigma_enters_the_likelihood(simulated):
    from bayeswl.config import load_model
    from bayeswl.likelihood import build_likelihood
    from bayeswl.model import ModelSpace

    model = load_model(REPO / "models/nfw_main_sub.yaml")
    # option 7: χ² and normalisation separate simply (the exact form adds σ-free Jacobians)
    like_spec = model.likelihood.model_copy(update={"form": "option7"})
    space = ModelSpace(model.model_copy(update={"likelihood": like_spec}))
    t = simulated.copy()
    t["sigma_e"] = np.full(len(t), 0.1)
    like = build_likelihood(space, t)
    assert np.allclose(like.sigma, np.hypot(0.3, 0.1))
    theta = space.transform(np.full((1, 8), 0.45))
    ref = build_likelihood(space, simulated)
    # ln L with σ' = √(0.3² + 0.1²): χ² scales by σ²/σ'², the normalisation by ln σ'²
    s0, s1 = 0.3**2, 0.1**2 + 0.09
    chi2 = -2 * (ref.batch(theta)[0] - ref.log_norm)
    expect = -0.5 * chi2 * s0 / s1 - len(t) * np.log(2 * np.pi * s1)
    assert like.batch(theta)[0] == pytest.approx(expect, rel=1e-9)


def test_round_trip_through_the_sky_gives_the_same_fit(simulated, tmp_path):
    from bayeswl.config import load_model
    from bayeswl.fit import fit_catalogue

    _sky_table(simulated).write(tmp_path / "c.fits")
    back = read_sky_catalogue(tmp_path / "c.fits", COLS, CENTRE)
    model = load_model(REPO / "models/nfw_main.yaml")
    a = fit_catalogue(simulated, model, nlive=40, seed=3, progress=False, check_truth=False)
    b = fit_catalogue(back, model, nlive=40, seed=3, progress=False)
    assert b.logz == pytest.approx(a.logz, abs=1e-6)
    assert np.allclose(a.estimates["ml"], b.estimates["ml"], rtol=1e-6, atol=1e-6)


def test_cluster_file_generates_table1_priors():
    from bayeswl.priors import Circle, Gaussian
    from bayeswl.realdata.clusters import load_clusters

    clusters, _ = load_clusters(DATA / "bullet_sample/clusters.yaml")
    assert len(clusters) == 30
    c = clusters[0]
    m = c.model()
    main, sub = m.halos
    px, py = c.peak_positions()["sub1"]
    assert isinstance(main.priors["x"], Gaussian) and main.priors["x"].sigma == 30.0
    circ = sub.priors["position"]
    assert isinstance(circ, Circle) and circ.radius == 25.0
    assert (circ.x0, circ.y0) == pytest.approx((px, py))
    assert 40 <= np.hypot(px, py) <= 70
    assert [str(s) for s in m.statements] == ["main.m200 > sub1.m200"]
    # the calibrated settings of the shipped NFW + NFW model, with the file's nlive 100 and a
    # queue fitted to it (a third of the live set), as a run file's nlive would give
    shipped_sampler = load_model(shipped("models/nfw_main_sub.yaml")).sampler
    assert m.sampler == shipped_sampler.model_copy(update={"nlive": 100, "queue_size": 33,
                                                           "seed": 0})  # fmt: skip


def test_cluster_models_take_the_calibrated_sampler(tmp_path):
    """A real cluster is fitted with the sampler that SBC calibrated for the shipped model with
    as many halos (two sub-halos: 80 walks), not with a second set of defaults."""
    from bayeswl.realdata.clusters import load_clusters

    peak = "{ra: 150.0, dec: 2.0}"
    sub = "{ra: 150.0, dec: 2.012}"
    f = tmp_path / "c.yaml"
    f.write_text(
        "clusters:\n"
        f"  - {{name: one, catalogue: x.fits, centre: {peak},\n"
        f"      peaks: {{main: {peak}, sub1: {sub}}}}}\n"
        f"  - {{name: two, catalogue: x.fits, centre: {peak},\n"
        f"      peaks: {{main: {peak}, sub1: {sub}, sub2: {{ra: 150.0, dec: 1.988}}}}}}\n"
        f"  - {{name: own, catalogue: x.fits, centre: {peak}, peaks: {{main: {peak}}},\n"
        "      model: {sampler: {walks: 40, queue_size: 20}}}\n"
    )
    one, two, own = (c.model().sampler for c in load_clusters(f)[0])
    for got, name in ((one, "nfw_main_sub"), (two, "nfw_main_two_subs")):
        assert got == load_model(shipped(f"models/{name}.yaml")).sampler.model_copy(
            update={"seed": 0}
        )
    assert (one.walks, two.walks) == (100, 160)
    assert (own.walks, own.queue_size, own.nlive) == (40, 20, 200)
    bad = tmp_path / "bad.yaml"
    bad.write_text(f.read_text().replace("walks: 40, queue_size: 20", "walks: -3"))
    with pytest.raises(BayeswlInputError, match=r"bad\.yaml \[cluster own\]: sampler\.walks: .*-3"):
        load_clusters(bad)


def test_cluster_file_errors(tmp_path):
    from bayeswl.realdata.clusters import load_clusters

    bad = tmp_path / "c.yaml"
    bad.write_text(
        "clusters:\n  - name: a\n    catalogue: x.fits\n    centre: {ra: 1, dec: 2}\n"
        "    peaks: {sub1: {ra: 1, dec: 2}}\n"
    )
    with pytest.raises(BayeswlInputError, match=r"clusters\[0\]\.peaks: peaks need at least"):
        load_clusters(bad)
    good = bad.read_text().replace("peaks: {sub1:", "peaks: {main:")
    bad.write_text(good + "    field_size: 3 arcmin\n    z_lens: 0.3\n")
    (c,), _ = load_clusters(bad)
    assert (c.field_size, c.z_lens, c.seed) == (180.0, 0.3, 0)
    for extra, fragment in (
        ("z_lens: high", "clusters[0].z_lens"),
        ("z_lens: 12", "clusters[0].z_lens: must lie in (0, 10)"),
        ("field_size: 3 kg", "clusters[0].field_size"),
        ("seed: true", "clusters[0].seed"),
        ("colour: red", "clusters[0].colour: unknown key"),
    ):
        bad.write_text(good + f"    {extra}\n")
        with pytest.raises(BayeswlInputError, match=re.escape(fragment)) as exc:
            load_clusters(bad)
        assert "\n" not in str(exc.value)
    bad.write_text("clusters: []\n")
    with pytest.raises(BayeswlInputError, match="clusters"):
        load_clusters(bad)


@pytest.mark.slow
def test_bulleticity_recovers_injected_offset(tmp_path):
    """30 simulated clusters (shipped in tests/data) with b_r = +2″, b_t = 0 (slow: 30 fits,
    ~100 CPU-s; the default suite runs the same pipeline on two of them in
    test_bulleticity_rerun_refits_a_cluster_whose_catalogue_changed)."""
    from bayeswl.realdata.fit_clusters import run_bulleticity

    with warnings.catch_warnings():
        warnings.simplefilter("error", DroppedRowsWarning)
        res = run_bulleticity(
            DATA / "bullet_sample/clusters.yaml", tmp_path, workers=2, progress=False
        )
    assert res["fits"]["done"] == 30 and len(res["subhalos"]) == 30
    s = res["stack"]["ml"]
    br, bt = s["b_r"], s["b_t"]
    assert abs(br["weighted"] - 2.0) < 3 * br["weighted_err"]
    assert br["significance"] > 3
    assert abs(bt["weighted"]) < 3 * bt["weighted_err"]
    assert (tmp_path / "report/bulleticity.md").exists()
    assert (tmp_path / "report/bulleticity.png").read_bytes()[:4] == b"\x89PNG"
    kpc = s["kpc_per_arcsec_mean"]
    assert kpc == pytest.approx(6.68, rel=0.01)  # proper kpc per arcsec at z = 0.6 (H0 = 70)


def test_bulleticity_rerun_refits_a_cluster_whose_catalogue_changed(tmp_path, capsys):
    """A rerun keeps the fits of unchanged clusters and fits again (old result set aside) one
    whose catalogue changed; a cluster name that is a path is refused."""
    import shutil

    import yaml
    from astropy.table import Table

    from bayeswl.realdata.fit_clusters import run_bulleticity

    spec = yaml.safe_load((DATA / "bullet_sample/clusters.yaml").read_text())
    spec["clusters"] = spec["clusters"][:2]
    spec["defaults"]["model"]["sampler"]["nlive"] = 40
    for c in spec["clusters"]:
        shutil.copy(DATA / "bullet_sample" / c["catalogue"], tmp_path / c["catalogue"])
    path = tmp_path / "clusters.yaml"
    path.write_text(yaml.safe_dump(spec))
    out = tmp_path / "out"
    first = run_bulleticity(path, out, workers=1, progress=False)
    assert (out / "report/bulleticity.md").exists()
    assert (out / "report/bulleticity.png").read_bytes()[:4] == b"\x89PNG"
    # proper kpc per arcsec at z = 0.6 (H0 = 70, Ωm = 0.3)
    assert first["stack"]["ml"]["kpc_per_arcsec_mean"] == pytest.approx(6.68, rel=0.01)
    results = {c["name"]: out / f"results/{c['name']}/data/{c['name']}_model/r0000.h5"
               for c in spec["clusters"]}  # fmt: skip
    before = {n: p.stat().st_mtime_ns for n, p in results.items()}
    capsys.readouterr()
    cat = tmp_path / spec["clusters"][1]["catalogue"]
    t = Table.read(cat, hdu=1)
    t[:-20].write(cat, overwrite=True)  # twenty galaxies fewer
    res = run_bulleticity(path, out, workers=1, progress=False)
    err = capsys.readouterr().err
    assert res["fits"] == {"total": 2, "done": 2, "failed": 0, "ran": 1}
    assert "cluster sim01: catalogue changed since its fit; fitting it again" in err
    assert results["sim00"].stat().st_mtime_ns == before["sim00"]
    assert results["sim01"].stat().st_mtime_ns != before["sim01"]
    assert len(list((out / "superseded").rglob("r0000.h5"))) == 1
    spec["clusters"][0]["name"] = "../../../outside/X"
    path.write_text(yaml.safe_dump(spec))
    with pytest.raises(BayeswlInputError, match=r"clusters\[0\].name: a name must be"):
        run_bulleticity(path, out, workers=1, progress=False)
    assert not (tmp_path.parent / "outside").exists()
