"""Inputs refused (or honoured) where they enter, in one line naming file, key and value: the
second round of hostile use (issue 27: units, empty cells, booleans, seeds a result cannot
store, alias bombs, sizes, colliding mass folders, names)."""

import os

import astropy.units as u
import h5py
import numpy as np
import pytest
from astropy.io import fits
from astropy.table import Table

from bayeswl.batch.runspec import check_masses, check_realisations
from bayeswl.catalogue import read_catalogue, write_catalogue
from bayeswl.config import field_from_dict, load_model, model_from_dict, parse_yaml_text
from bayeswl.errors import SEED_MAX, BayeswlInputError
from bayeswl.fileio import safe_name
from bayeswl.simulate import simulate

from .conftest import TINY_FIELD, cli, one_line_error

MODEL = {
    "name": "sis_tiny",
    "halos": {
        "h": {"profile": "sis", "x": "uniform(-5, 5)", "y": "fixed(0)", "m200": "fixed(8e14)"}
    },  # fmt: skip
    "sampler": {"nlive": 20, "queue_size": 10, "seed": 3},
}
FIELD = TINY_FIELD


@pytest.fixture(scope="module")
def table():
    return simulate(field_from_dict(FIELD), 0)


def _one_line(capsys, *args) -> str:
    return one_line_error(*cli(capsys, *args))


# -- catalogue columns -------------------------------------------------------------------------


def test_position_units_are_honoured_and_wrong_kinds_refused(table, tmp_path):
    keep = Table({c: np.asarray(table[c]) for c in ("x", "y", "e1", "e2")})
    arcmin = keep.copy()
    arcmin["x"] = arcmin["x"] / 60.0 * u.arcmin
    arcmin["y"] = arcmin["y"] / 3600.0 * u.deg
    arcmin.write(tmp_path / "arcmin.ecsv")
    got = read_catalogue(tmp_path / "arcmin.ecsv")
    assert np.allclose(got["x"], keep["x"], rtol=1e-12) and np.allclose(got["y"], keep["y"])
    wrong = keep.copy()
    wrong["x"] = wrong["x"] * u.kpc
    wrong.write(tmp_path / "kpc.ecsv")
    with pytest.raises(BayeswlInputError, match=r"kpc.ecsv: x: unit kpc cannot be read as arcsec"):
        read_catalogue(tmp_path / "kpc.ecsv")


def test_empty_cells_booleans_and_string_members_are_refused(table, tmp_path):
    keep = Table({c: np.asarray(table[c]) for c in ("x", "y", "e1", "e2")})
    keep.write(tmp_path / "c.csv", format="ascii.csv")
    lines = (tmp_path / "c.csv").read_text().splitlines()
    lines[3] = ",".join(["", *lines[3].split(",")[1:]])  # an empty x cell in row 2
    (tmp_path / "c.csv").write_text("\n".join(lines) + "\n")
    with pytest.raises(BayeswlInputError, match=r"c.csv: x: 1 empty cell\(s\), first at row 2"):
        read_catalogue(tmp_path / "c.csv")
    boolean = keep.copy()
    boolean["e1"] = np.zeros(len(boolean), dtype=bool)
    boolean.write(tmp_path / "b.ecsv")
    with pytest.raises(BayeswlInputError, match="e1: expected one number per galaxy, got bool"):
        read_catalogue(tmp_path / "b.ecsv")
    members = keep.copy()
    members["member"] = ["no"] * len(members)
    members.write(tmp_path / "m.ecsv")
    with pytest.raises(BayeswlInputError, match=r"member: expected true/false .* \(got 'no'\)"):
        read_catalogue(tmp_path / "m.ecsv")


def test_fits_with_two_tables_and_virtual_hdf5_are_refused(table, tmp_path):
    keep = Table({c: np.asarray(table[c]) for c in ("x", "y", "e1", "e2")})
    hdus = fits.HDUList([fits.PrimaryHDU(), fits.table_to_hdu(keep), fits.table_to_hdu(keep)])
    hdus[1].name, hdus[2].name = "A", "B"
    hdus.writeto(tmp_path / "two.fits")
    with pytest.raises(BayeswlInputError, match=r"two.fits: several tables \(HDU 1 'A', HDU 2"):
        read_catalogue(tmp_path / "two.fits")
    write_catalogue(table, tmp_path / "src.h5")
    with h5py.File(tmp_path / "src.h5", "r") as f:
        ds = f["catalogue"]
        layout = h5py.VirtualLayout(shape=ds.shape, dtype=ds.dtype)
        layout[:] = h5py.VirtualSource(str(tmp_path / "src.h5"), "catalogue", shape=ds.shape)
    with h5py.File(tmp_path / "vds.h5", "w") as f:
        f.create_virtual_dataset("catalogue", layout)
    os.remove(tmp_path / "src.h5")  # its source gone: h5py would read zeros
    with pytest.raises(BayeswlInputError, match="vds.h5: catalogue: a virtual dataset"):
        read_catalogue(tmp_path / "vds.h5")


@pytest.mark.parametrize(
    "meta, says",
    [
        ({"seed": 2**70}, "meta.seed: expected an integer"),
        ({"seed": "abc"}, "meta.seed"),
        ({"realisation": 1.5}, "meta.realisation"),
        ({"z_lens": "abc"}, "meta.z_lens: expected a redshift"),
        ({"truth": {"h": {"profile": "sis", "x": "1", "y": 0}}}, "meta.truth.h.x: expected a"),
        ({"truth": {"h": {"profile": "sis", "x": None, "y": 0}}}, "meta.truth.h.x"),
        ({"truth": {"h": {"profile": "sis", "x": [1], "y": 0}}}, "meta.truth.h.x"),
        ({"truth": {"h": {"profile": "sis", "x": 1.0}}}, "meta.truth.h.y: missing key"),
    ],
)
def test_catalogue_metadata_a_fit_reads_is_checked(table, tmp_path, meta, says):
    t = table.copy()
    t.meta.update(meta)
    write_catalogue(t, tmp_path / "c.h5")
    with pytest.raises(BayeswlInputError, match=says):
        read_catalogue(tmp_path / "c.h5")


# -- YAML and model values -----------------------------------------------------------------------


def _alias_bomb(levels: int = 9) -> str:
    lines, prev = [], None
    for i in range(levels):
        items = ['"x"'] * 9 if prev is None else [f"*a{prev}"] * 9
        lines.append(f"  a{i}: &a{i} [{', '.join(items)}]")
        prev = i
    return "name: bomb\ndescription:\n" + "\n".join(lines) + "\n"


def test_alias_bombs_deep_nesting_and_huge_files_are_refused(tmp_path):
    with pytest.raises(BayeswlInputError, match="m.yaml: expands to more than 200000 values"):
        parse_yaml_text(_alias_bomb(), source="m.yaml")
    deep = "a: " + "[" * 20000 + "]" * 20000 + "\n"
    with pytest.raises(BayeswlInputError, match="deep.yaml: .*nested"):
        parse_yaml_text(deep, source="deep.yaml")
    with pytest.raises(BayeswlInputError, match="/dev/zero: not a regular file"):
        load_model("/dev/zero")
    big = tmp_path / "big.yaml"
    big.write_text("name: x\n" + "#" * (1 << 21) + "\n")
    with pytest.raises(BayeswlInputError, match=r"big.yaml: \d+ bytes: a YAML input is at most"):
        load_model(big)


@pytest.mark.parametrize(
    "path, value, says",
    [
        (("sampler", "seed"), True, "sampler.seed: expected a number, not the boolean True"),
        (("sampler", "seed"), 2**64, f"sampler.seed: .*less than or equal to {SEED_MAX}"),
        (("sampler", "dlogz"), float("inf"), "sampler.dlogz: .*finite"),
        (("sampler", "dlogz"), True, "sampler.dlogz: expected a number, not the boolean"),
        (("sampler", "walks"), 2**64, "sampler.walks: .*less than or equal to"),
        (("likelihood", "z_source"), float("inf"), "likelihood.z_source"),
    ],
)
def test_model_numbers_are_numbers_within_what_can_be_stored(path, value, says):
    d = {**MODEL, "sampler": dict(MODEL["sampler"]), "likelihood": {}}
    d[path[0]][path[1]] = value
    with pytest.raises(BayeswlInputError, match=says):
        model_from_dict(d, source="m.yaml")


@pytest.mark.parametrize("name", ["sub.1", "~", "1", "hé", "a b", ""])
def test_halo_names_are_identifiers(name):
    d = {**MODEL, "halos": {name: MODEL["halos"]["h"]}}
    with pytest.raises(BayeswlInputError, match="a halo name must be"):
        model_from_dict(d, source="m.yaml")
    f = {**FIELD, "halos": {name: FIELD["halos"]["h"]}}
    with pytest.raises(BayeswlInputError, match="a halo name must be"):
        field_from_dict(f)


@pytest.mark.parametrize(
    "cosmology, says",
    [
        ({"H0": -70, "Om0": 0.3}, "cosmology.H0"),
        ({"H0": 0, "Om0": 0.3}, "cosmology.H0"),
        ({"H0": 70, "Om0": 50}, "cosmology.Om0"),
        ({"H0": 70, "Om0": -0.1}, "cosmology.Om0"),
        ([70, 0.3], "cosmology: expected a name .* or a mapping"),
        (70, "cosmology: expected a name .* or a mapping"),
        ("NoSuchCosmology", "unknown cosmology"),
    ],
)
def test_cosmologies_outside_physics_are_refused(cosmology, says):
    with pytest.raises(BayeswlInputError, match=says):
        model_from_dict({**MODEL, "cosmology": cosmology}, source="m.yaml")
    with pytest.raises(BayeswlInputError, match=says):
        field_from_dict({**FIELD, "cosmology": cosmology})


# -- names, masses, sizes, command line ------------------------------------------------------------


def test_names_with_a_trailing_newline_or_a_dot_start_are_refused():
    for bad in ("run\n", ".hidden", "../x", "a/b", "", 5, None):
        with pytest.raises(BayeswlInputError, match="a name must be"):
            safe_name(bad, source="f.yaml", key="configs")
    assert safe_name("nfw_main_sub+1.5", source="f", key="k") == "nfw_main_sub+1.5"


def test_masses_that_would_share_a_folder_or_are_not_masses_are_refused():
    with pytest.raises(
        BayeswlInputError, match="masses 5e\\+14 and 5.00001e\\+14 share the folder"
    ):
        check_masses([5e14, 5.00001e14], source="r.yaml", key="masses")
    for bad in (float("nan"), float("inf"), 0, -5e14, True, "abc"):
        with pytest.raises(BayeswlInputError, match="a mass must be a number from"):
            check_masses([bad], source="r.yaml", key="masses")
    assert check_masses(["8.0e14", 2e14], source="r.yaml", key="masses") == [8e14, 2e14]
    with pytest.raises(BayeswlInputError, match="must be an integer from 1 to"):
        check_realisations(100_000_000, source="command line", key="--realisations")


def test_command_line_numbers_are_checked_before_anything_runs(table, tmp_path, capsys):
    write_catalogue(table, tmp_path / "cat.h5")
    (tmp_path / "m.yaml").write_text(
        "name: m\nhalos:\n  h: {profile: sis, x: uniform(-5, 5), y: fixed(0), m200: fixed(8e14)}\n"
    )
    fit = ["fit", tmp_path / "cat.h5", "--model", tmp_path / "m.yaml", "--out", tmp_path / "f.h5"]
    line = _one_line(capsys, *fit, "--seed", 2**64)
    assert "--seed: must be from 0 to" in line
    line = _one_line(capsys, *fit, "--nlive", 1)
    assert "--nlive: must be from 10 to 100000 (got 1)" in line
    line = _one_line(capsys, *fit, "--seed", "abc")
    assert "--seed: not an integer: 'abc'" in line
    field = tmp_path / "field.yaml"
    field.write_text(str(FIELD).replace("'", '"'))
    for opt in ("--seed", "--realisation"):
        line = _one_line(capsys, "simulate", field, "--out", tmp_path / "c.h5", opt, -1)
        assert f"{opt}: must be from 0 to" in line
    assert not (tmp_path / "f.h5").exists() and not (tmp_path / "c.h5").exists()


def test_odd_yaml_keys_symlink_loops_huge_numbers_and_a_damaged_tasks_file(tmp_path, capsys):
    from bayeswl.batch.store import RunStore

    with pytest.raises(BayeswlInputError, match="line 2, column 3: a key must be a plain value"):
        parse_yaml_text("name: x\n? [a, b]\n: 1\n", source="k.yaml")
    with pytest.raises(BayeswlInputError, match="a key must be a plain value"):
        parse_yaml_text("name: x\n? {a: 1}\n: 1\n", source="k.yaml")
    (tmp_path / "a.yaml").symlink_to(tmp_path / "b.yaml")
    (tmp_path / "b.yaml").symlink_to(tmp_path / "a.yaml")
    with pytest.raises(BayeswlInputError, match="a.yaml: cannot read: Too many levels of symbolic"):
        load_model(tmp_path / "a.yaml")
    d = {**MODEL, "sampler": {"nlive": int("9" * 400)}}
    with pytest.raises(BayeswlInputError, match="sampler.nlive: Input should be less than or"):
        model_from_dict(d, source="m.yaml")
    run = tmp_path / "run"
    run.mkdir()
    (run / "run.yaml").write_text("x: 1\n")
    (run / "tasks.json").write_text("garbage{")
    line = _one_line(capsys, "status", run)
    assert "tasks.json: damaged (not a JSON list of task keys)" in line
    (run / "tasks.json").write_text('["../../escape/r0000"]')
    with pytest.raises(BayeswlInputError, match="a name must be"):
        RunStore(run).all_tasks()
