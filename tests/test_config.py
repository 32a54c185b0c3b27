"""Bad input gives one clear line naming file, key and value; nothing is half written."""

import subprocess
import sys

import pytest
import yaml

from bayeswl.config import SamplerSpec, load_field, load_model
from bayeswl.errors import BayeswlInputError

from .conftest import REPO

FIELD = (REPO / "runs/fields/baseline.yaml").read_text()
MODEL = (REPO / "models/nfw_main_sub.yaml").read_text()


def _write(tmp_path, text, name="bad.yaml"):
    p = tmp_path / name
    p.write_text(text)
    return p


@pytest.mark.parametrize(
    "old,new,key,value",
    [
        (
            "profile: nfw, x: 0, y: 0",
            "profile: hernquist, x: 0, y: 0",
            "halos.main.profile",
            "hernquist",
        ),
        ("m200: 8.0e14", "m200: -8.0e14", "halos.main.m200", "-8.0e14"),  # YAML 1.1: a string
        ("m200: 8.0e14", "m200: eight", "halos.main.m200", "eight"),
        ("m200: 8.0e14", "m200: '8e14 kg m'", "halos.main.m200", "8e14 kg m"),
        ("y: 49", "y: '49 kg'", "halos.sub1.y", "49 kg"),
        ("sigma_int: 0.3", "sigma_int: 1.2", "galaxies.sigma_int", "1.2"),
        ("density: 80", "density: 0.001", "galaxies.density", "0.001"),
        ("density: 80", "densty: 80", "galaxies.densty", None),
        ("seed: 20130601\n", "", "seed", None),
        ("pixel_noise: 0.0", "pixel_noise: [0.1]", "contaminants.pixel_noise", None),
    ],
)
def test_bad_field(tmp_path, old, new, key, value):
    assert old in FIELD
    p = _write(tmp_path, FIELD.replace(old, new, 1))
    with pytest.raises(BayeswlInputError) as exc:
        load_field(p)
    msg = str(exc.value)
    assert "\n" not in msg and str(p) in msg and key in msg
    if value is not None:
        assert value in msg


def test_units_are_converted(tmp_path):
    p = _write(tmp_path, FIELD.replace("y: 49", "y: '0.8166666666666667 arcmin'"))
    assert load_field(p).truth()["sub1"]["y"] == pytest.approx(49.0)


def test_malformed_yaml(tmp_path):
    p = _write(tmp_path, "halos: {main: [1, 2\n")
    with pytest.raises(BayeswlInputError, match=r"bad\.yaml: malformed YAML: line"):
        load_field(p)


@pytest.mark.parametrize(
    "old,new,key",
    [
        ("m200: uniform(0.5e14, 49e14)", "m200: uniform(49e14, 0.5e14)", "halos.main.m200"),
        ("x: gaussian(0, 30)", "x: gaussian(0, -30)", "halos.main.x"),
        ("x: gaussian(0, 30)", "x: gaussian(0)", "halos.main.x"),
        ("x: gaussian(0, 30)", "x: cauchy(0, 30)", "halos.main.x"),
        ("position: circle(0, 49, 25)", "position: uniform(0, 49)", "halos.sub1.position"),
        (
            "c200: uniform(1, 10)\n  sub1",
            "c200: uniform(1, 10)\n    mass: uniform(1, 2)\n  sub1",
            "halos.main.mass",
        ),
        ("profile: nfw\n    x:", "profile: nfw2\n    x:", "halos.main.profile"),
        ("  - main.m200 > sub1.m200", "  - main.m200 > sub9.m200", "statements[0]"),
        ("nlive: 200", "nlive: lots", "sampler.nlive"),
        ("queue_size: 40 ", "queue_size: 400 ", "sampler"),
        ("sample: rwalk", "sample: auto", "sampler.sample"),
        ("sigma_int: 0.3", "sigma_int: 0", "likelihood.sigma_int"),
        ("m200: uniform(0.5e13, 49e13)", "m200: uniform(-1e13, 49e13)", "halos.sub1.m200"),
    ],
)
def test_bad_model(tmp_path, old, new, key):
    assert old in MODEL
    p = _write(tmp_path, MODEL.replace(old, new, 1))
    with pytest.raises(BayeswlInputError) as exc:
        load_model(p)
    msg = str(exc.value)
    assert "\n" not in msg and str(p) in msg and key in msg


def test_default_queue_follows_a_small_live_set():
    """Left out, the queue is 40 walks or a third of the live set where that is less; set
    explicitly, any queue up to nlive is taken, beyond it an error."""
    assert SamplerSpec().queue_size == 40
    assert SamplerSpec(nlive=500).queue_size == 40
    assert SamplerSpec(nlive=60).queue_size == 20
    assert SamplerSpec(nlive=30, queue_size=30).queue_size == 30
    with pytest.raises(ValueError, match="queue_size 35 exceeds nlive 30"):
        SamplerSpec(nlive=30, queue_size=35)


def test_shipped_models_load():
    names = {p.stem: load_model(p) for p in (REPO / "models").glob("*.yaml")}
    assert {
        "nfw_main_sub",
        "nfw_main_sub_noisefree",
        "nfw_main_two_subs",
        "enfw_main_sub",
        "sie_main_sub",
        "nfw_main",
    } <= set(names)
    for m in names.values():
        assert m.sampler.sample != "unif"  # fixed explicitly in every shipped model
    assert load_model(REPO / "models/nfw_main_sub_noisefree.yaml").likelihood.sigma == 0.01


def test_cli_error_is_one_line_and_keeps_existing_output(tmp_path):
    bad = _write(tmp_path, FIELD.replace("profile: nfw, x: 0, y: 0", "profile: blob, x: 0, y: 0"))
    out = tmp_path / "cat.h5"
    out.write_bytes(b"precious")
    r = subprocess.run(
        [sys.executable, "-m", "bayeswl.cli", "simulate", str(bad), "--out", str(out)],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "halos.main.profile" in lines[0] and "blob" in lines[0]
    assert out.read_bytes() == b"precious"


def test_empty_or_nan_catalogue_rejected(tmp_path, make_field):
    from bayeswl.catalogue import read_catalogue, write_catalogue
    from bayeswl.simulate import simulate

    t = simulate(make_field(), 0)
    t["e1"][5] = float("nan")
    p = write_catalogue(t, tmp_path / "nan.h5")
    with pytest.raises(
        BayeswlInputError, match=r"nan\.h5: e1: 1 non-finite value\(s\), first at row 5"
    ):
        read_catalogue(p)
    p = write_catalogue(t[:0], tmp_path / "empty.h5")
    with pytest.raises(BayeswlInputError, match="empty catalogue"):
        read_catalogue(p)


def test_field_yaml_is_kept_in_catalogue(make_field):
    from bayeswl.simulate import simulate

    t = simulate(make_field(), 0)
    assert yaml.safe_load(t.meta["config_yaml"])["halos"]["sub1"]["y"] == 49


def test_flow_style_priors_parse_like_block_style():
    from bayeswl.config import model_from_dict, parse_yaml_text

    flow = parse_yaml_text(
        "halos:\n  h: {profile: sis, x: gaussian(0, 30), y: uniform(-5, 5), m200: fixed(8e14)}\n"
        "  s: {profile: sis, position: circle(0, 49, 25), m200: uniform(1e13, 1e14)}\n",
        source="flow.yaml",
    )
    block = parse_yaml_text(
        "halos:\n  h:\n    profile: sis\n    x: gaussian(0, 30)\n    y: uniform(-5, 5)\n"
        "    m200: fixed(8e14)\n  s:\n    profile: sis\n    position: circle(0, 49, 25)\n"
        "    m200: uniform(1e13, 1e14)\n",
        source="block.yaml",
    )
    assert flow == block
    assert model_from_dict(flow, source="flow.yaml").free_parameters() == [
        "h.x", "h.y", "s.x", "s.y", "s.m200"
    ]  # fmt: skip


def test_model_priors_take_units_like_field_files():
    import yaml

    from bayeswl.config import model_from_dict
    from bayeswl.priors import Fixed, Gaussian, Uniform

    d = yaml.safe_load((REPO / "models/nfw_main.yaml").read_text())
    d["halos"]["main"].update(
        x="gaussian(0, 0.5) arcmin", y="0.5 arcmin", m200="uniform(0.5, 49) 1e14 solMass"
    )
    pri = model_from_dict(d, source="m.yaml").halos[0].priors
    assert pri["x"] == Gaussian(0.0, 30.0) and pri["y"] == Fixed(30.0)
    assert pri["m200"].lo == pytest.approx(0.5e14) and isinstance(pri["m200"], Uniform)
    d["halos"]["main"]["x"] = "gaussian(0, 0.5) kg"
    with pytest.raises(
        BayeswlInputError, match=r"m.yaml: halos.main.x: wrong unit, expected arcsec"
    ):
        model_from_dict(d, source="m.yaml")


def test_model_built_in_python_is_validated_and_keeps_its_text():
    from bayeswl.config import LikelihoodSpec, ModelConfig, ModelHalo, load_model
    from bayeswl.priors import Gaussian, Uniform

    halo = ModelHalo(name="main", profile="nfw", priors={
        "x": Gaussian(0, 30), "y": Gaussian(0, 30), "m200": Uniform(5e13, 4.9e15),
        "c200": Uniform(1, 10)})  # fmt: skip
    m = ModelConfig(name="py", halos=(halo,))
    again = load_model_text(m.text)
    assert again.halos == m.halos and again.likelihood == m.likelihood
    with pytest.raises(BayeswlInputError, match="z_source: sources must lie behind the lens"):
        ModelConfig(name="bad", halos=(halo,), likelihood=LikelihoodSpec(z_source=0.5))
    bad = ModelHalo(name="main", profile="nfw", priors={**halo.priors, "c200": Uniform(-1, 10)})
    with pytest.raises(BayeswlInputError, match="halos.main.c200: prior support leaves"):
        ModelConfig(name="bad", halos=(bad,))
    # a YAML model's text is its file, unchanged
    path = REPO / "models/nfw_main_sub.yaml"
    assert load_model(path).text == path.read_text()


def load_model_text(text: str):
    import yaml

    from bayeswl.config import model_from_dict

    return model_from_dict(yaml.safe_load(text), source="<text>", text=text)


def test_cosmology_by_name():
    import astropy.cosmology as apc
    import yaml

    from bayeswl.config import model_from_dict
    from bayeswl.model import ModelSpace

    d = yaml.safe_load((REPO / "models/nfw_main.yaml").read_text())
    d["cosmology"] = "Planck18"
    geo = ModelSpace(model_from_dict(d, source="m.yaml")).geometry
    assert geo.d_l == pytest.approx(apc.Planck18.angular_diameter_distance(0.6).to_value("Mpc"))
    assert geo.d_l != pytest.approx(ModelSpace(model_from_dict(
        {**d, "cosmology": None}, source="m.yaml")).geometry.d_l, rel=1e-3)  # fmt: skip
    d["cosmology"] = "Planck99"
    with pytest.raises(
        BayeswlInputError, match=r"^m.yaml: cosmology: unknown cosmology; known: .*Planck18"
    ):
        model_from_dict(d, source="m.yaml")


def test_cosmology_from_parameters_is_astropys_and_shared():
    import astropy.cosmology as apc
    import astropy.units as u
    import numpy as np

    from bayeswl.cosmology import make_cosmology

    spec = {"name": "FlatLambdaCDM", "H0": 67.0, "Om0": 0.31, "Tcmb0": 0}
    c1 = make_cosmology(spec)
    ref = apc.FlatLambdaCDM(H0=67.0, Om0=0.31, Tcmb0=0)
    assert c1 == ref
    z = np.array([0.3, 0.6, 1.5])
    np.testing.assert_array_equal(
        c1.angular_diameter_distance(z).value, ref.angular_diameter_distance(z).value
    )
    # the same parameters in another order give the same (immutable) instance; others do not
    assert make_cosmology(dict(reversed(list(spec.items())))) is c1
    assert make_cosmology({**spec, "H0": 70.0}) is not c1
    # a list-valued parameter is not hashable: built each time, still astropy's cosmology
    nu = {"name": "FlatLambdaCDM", "H0": 70, "Om0": 0.3, "Tcmb0": 2.7, "m_nu": [0, 0, 0.06]}
    got = make_cosmology(nu)
    assert got.m_nu[-1] == 0.06 * u.eV and got is not make_cosmology(nu)
    with pytest.raises(BayeswlInputError, match=r"cosmology\.name: unknown astropy"):
        make_cosmology({**spec, "name": "NoSuchCosmology"})
