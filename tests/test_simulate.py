"""Simulated catalogues: counts, p(z), foreground fraction, members, bias, reproducibility, IO."""

import numpy as np
import pytest
from astropy.table import Table
from scipy import integrate, stats

from bayeswl.catalogue import read_catalogue, write_catalogue
from bayeswl.cosmology import LensGeometry
from bayeswl.lensing import lens_shape
from bayeswl.profiles.nfw import nfw_h, nfw_scales
from bayeswl.simulate import SMAIL_MEDIAN_OVER_ZSTAR, Simulator, simulate, smail_distribution


def test_baseline_has_889_galaxies(make_field):
    t = simulate(make_field(), 0)
    assert len(t) == 889  # 80 / arcmin² × (200/60)² = 888.9
    assert set(
        ["x", "y", "z", "e1", "e2", "e1_int", "e2_int", "kappa", "g1", "g2", "member"]
    ) <= set(t.colnames)
    assert np.all(np.abs(t["x"]) <= 100) and np.all(np.abs(t["y"]) <= 100)


def test_poisson_count(make_field):
    counts = [len(simulate(make_field(galaxies__poisson=True), k)) for k in range(40)]
    assert abs(np.mean(counts) - 888.9) < 4 * np.sqrt(888.9 / 40)
    assert len(set(counts)) > 5


def _smail_pdf(z, z_star):
    return z**2 * np.exp(-((z / z_star) ** 1.5))


def test_pz_median_is_z_med():
    z_med = 1.0
    z_star = z_med / SMAIL_MEDIAN_OVER_ZSTAR
    norm = integrate.quad(_smail_pdf, 0, np.inf, args=(z_star,))[0]
    below = integrate.quad(_smail_pdf, 0, z_med, args=(z_star,))[0]
    assert below / norm == pytest.approx(0.5, abs=1e-9)
    assert SMAIL_MEDIAN_OVER_ZSTAR == pytest.approx(1.412, abs=1e-3)  # CONVENTIONS' 1.412
    assert smail_distribution(z_med).median() == pytest.approx(z_med, rel=1e-10)


def test_foreground_fraction_matches_integral(make_field):
    f = make_field(galaxies__density=4000, galaxies__redshift={"kind": "smail", "z_med": 1.0})
    t = simulate(f, 0)
    z_star = 1.0 / SMAIL_MEDIAN_OVER_ZSTAR
    p_fg = (
        integrate.quad(_smail_pdf, 0, 0.6, args=(z_star,))[0]
        / integrate.quad(_smail_pdf, 0, np.inf, args=(z_star,))[0]
    )
    frac = np.mean(t["z"] <= 0.6)
    assert abs(frac - p_fg) < 4 * np.sqrt(p_fg * (1 - p_fg) / len(t))
    fg = t["z"] <= 0.6
    assert np.all(t["kappa"][fg] == 0) and np.all(t["g1"][fg] == 0)
    # foreground galaxies are unlensed: observed = intrinsic (no bias or noise here)
    assert np.allclose(t["e1"][fg], t["e1_int"][fg]) and np.allclose(t["e2"][fg], t["e2_int"][fg])


def test_members_follow_projected_nfw(make_field):
    f = make_field(contaminants__member_fraction=1.0)
    t = simulate(f, 0)
    mem = t[t["member"]]
    assert len(mem) == 889 and np.all(mem["z"] == 0.6) and np.all(mem["kappa"] == 0)
    geo = LensGeometry(0.6)
    truth = f.truth()["main"]
    theta_s, _ = nfw_scales(truth["m200"], truth["c200"], geo)
    r = np.hypot(mem["x"], mem["y"])
    r = r[r < 100.0]  # the inscribed circle, where the field cuts nothing off

    def cdf(rr):
        return nfw_h(np.asarray(rr) / theta_s) / nfw_h(100.0 / theta_s)

    assert stats.kstest(r, cdf).pvalue > 0.01
    # the same test rejects members spread uniformly over the disc
    uniform_r = 100 * np.sqrt(np.random.default_rng(0).uniform(size=r.size))
    assert stats.kstest(uniform_r, cdf).pvalue < 1e-6


def test_additive_bias_is_one_constant_per_realisation(make_field):
    f = make_field(contaminants__shape_bias=0.01)
    sim = Simulator(f)
    biases = []
    for k in range(3):
        t = sim.realisation(k)
        e_int = t["e1_int"] + 1j * t["e2_int"]
        g = t["g1"] + 1j * t["g2"]
        c = (t["e1"] + 1j * t["e2"]) - lens_shape(e_int, g)
        assert np.allclose(c, c[0], atol=1e-12)
        assert c[0] == pytest.approx(complex(*t.meta["shape_bias"]), abs=1e-12)
        biases.append(c[0])
    assert len({round(abs(b), 12) for b in biases}) == 3


def test_pixel_noise_is_per_galaxy(make_field):
    t = simulate(make_field(contaminants__pixel_noise=0.01), 0)
    e_int = t["e1_int"] + 1j * t["e2_int"]
    n = (t["e1"] + 1j * t["e2"]) - lens_shape(e_int, t["g1"] + 1j * t["g2"])
    # A ~ N(0, 0.01) along a random direction: each component has variance σ²/2
    assert np.std(n.real) == pytest.approx(0.01 / np.sqrt(2), rel=0.1)
    assert abs(np.mean(n)) < 5 * 0.01 / np.sqrt(len(t))


def test_realisation_alone_equals_realisation_in_batch(make_field):
    f = make_field(
        contaminants__shape_bias=0.01,
        contaminants__pixel_noise=0.01,
        galaxies__redshift={"kind": "smail", "z_med": 1.0},
        contaminants__member_fraction=0.1,
        galaxies__poisson=True,
    )
    sim = Simulator(f)
    batch = [sim.realisation(k) for k in range(100)]
    alone = Simulator(f).realisation(57)
    for col in alone.colnames:
        assert np.array_equal(np.asarray(alone[col]), np.asarray(batch[57][col]))
    assert not np.array_equal(np.asarray(batch[56]["e1"][:10]), np.asarray(alone["e1"][:10]))


def test_contaminant_switch_leaves_other_draws(make_field):
    a = simulate(make_field(), 4)
    b = simulate(make_field(contaminants__pixel_noise=0.01), 4)
    assert np.array_equal(a["x"], b["x"]) and np.array_equal(a["e1_int"], b["e1_int"])


def test_noise_free_field_observes_pure_shear(make_field):
    t = simulate(make_field(galaxies__sigma_int=0.0), 0)
    g = t["g1"] + 1j * t["g2"]
    e = t["e1"] + 1j * t["e2"]
    assert np.allclose(e, lens_shape(np.zeros_like(g), g), atol=1e-14)


@pytest.mark.parametrize("suffix", [".h5", ".fits"])
def test_catalogue_round_trip(make_field, tmp_path, suffix):
    t = simulate(make_field(), 1)
    path = write_catalogue(t, tmp_path / f"cat{suffix}")
    back = read_catalogue(path)
    for col in t.colnames:
        assert np.array_equal(np.asarray(back[col]), np.asarray(t[col]))
    assert back.meta["truth"] == t.meta["truth"] and back.meta["seed"] == t.meta["seed"]
    if suffix == ".h5":
        plain = Table.read(path)  # astropy finds the table by itself
        assert len(plain) == len(t)
    assert not list(tmp_path.glob(".*tmp"))


def test_sie_and_two_sub_fields(make_field):
    f = make_field(
        halos={
            "main": {
                "profile": "sie",
                "x": 0,
                "y": 0,
                "m200": 8e14,
                "ellipticity": 0.2,
                "angle": 90,
            },
            "sub1": {"profile": "sis", "x": 0, "y": 49, "m200": 8e13},
            "sub2": {"profile": "nfw", "x": 49, "y": 49, "m200": 8e13, "concentration": 5},
        }
    )
    t = simulate(f, 0)
    assert set(t.meta["truth"]) == {"main", "sub1", "sub2"}
    assert np.all(np.isfinite(t["g1"]))


def test_unmeasurable_galaxies_are_left_out_and_counted(make_field):
    """A realisation whose bias pushes shapes past |e| = 1 keeps every other galaxy (with the
    same draws) and counts the lost ones; the same seed loses the same ones."""
    import numpy as np

    from bayeswl.simulate import simulate

    biased = make_field(contaminants__shape_bias=0.5, contaminants__pixel_noise=0.05)
    a, b = simulate(biased, 3), simulate(biased, 3)
    n_lost = a.meta["n_unmeasurable"]
    assert n_lost > 0 and len(a) + n_lost == a.meta["n_background"]
    assert np.all(np.hypot(a["e1"], a["e2"]) < 1)
    assert np.array_equal(a["e1"], b["e1"]) and b.meta["n_unmeasurable"] == n_lost
    # the kept galaxies are those of the same realisation without the cut (same streams)
    clean = simulate(make_field(), 3)
    assert set(np.round(a["x"], 12)) <= set(np.round(clean["x"], 12))
    assert clean.meta["n_unmeasurable"] == 0
