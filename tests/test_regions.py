"""Leaving out the galaxies of a region (the strong-lensing core, a mask): bayeswl.regions and
``likelihood.exclude_regions``."""

from __future__ import annotations

import numpy as np
import pytest

from bayeswl import likelihood as lk
from bayeswl.config import load_model, model_from_dict, read_yaml
from bayeswl.errors import BayeswlInputError
from bayeswl.model import ModelSpace
from bayeswl.regions import excluded, parse_region
from bayeswl.simulate import simulate

from .conftest import REPO


def test_regions_contain_what_their_geometry_says():
    # a 1″ lattice on [-20, 20]²: 31 × 31 points strictly inside the square |x|, |y| < 15.5,
    # and the lattice points of a disc of radius 5 (Gauss circle problem, r = 5: 81, strict <: 69)
    g = np.arange(-20.0, 21.0)
    x, y = (a.ravel() for a in np.meshgrid(g, g))
    square = parse_region("polygon(-15.5, -15.5, 15.5, -15.5, 15.5, 15.5, -15.5, 15.5)")
    assert square.contains(x, y).sum() == 31 * 31
    assert parse_region("circle(3, -2, 5)").contains(x, y).sum() == 69
    both = excluded([square, parse_region("circle(18, 18, 1.5)")], x, y)
    assert both.sum() == 31 * 31 + 9  # the disc of radius 1.5: a 3 × 3 block, outside the square


@pytest.mark.parametrize(
    "text",
    [
        "circle(0, 0)",
        "circle(0, 0, 0)",
        "box(1, 2, 3)",
        "polygon(0, 0, 1, 1)",
        "circle(0, nan, 3)",
        "circle(a, 0, 3)",
    ],
)
def test_malformed_regions_are_refused(text):
    with pytest.raises(ValueError):
        parse_region(text)


def _model(regions) -> dict:
    d = read_yaml(REPO / "models/nfw_main_sub.yaml")
    d["likelihood"]["exclude_regions"] = regions
    return d


def test_excluded_galaxies_leave_the_likelihood_as_if_they_were_not_in_the_catalogue():
    table = simulate(load_model_field(), 0)
    regions = ["circle(0, 0, 20)", "polygon(40, -60, 90, -60, 90, -10)"]
    model = model_from_dict(_model(regions), source="core.yaml")
    like = lk.build_likelihood(ModelSpace(model), table)
    r = np.hypot(table["x"], table["y"])
    # the triangle: above y = -60, left of x = 90, below the line y = x - 100
    tri = (table["y"] > -60) & (table["x"] < 90) & (table["y"] < table["x"] - 100)
    kept = table[~((r < 20) | tri)]
    plain = lk.build_likelihood(ModelSpace(load_model(REPO / "models/nfw_main_sub.yaml")), kept)
    assert 0 < len(table) - like.e.size == int(np.sum((r < 20) | tri))
    theta = ModelSpace(model).transform(np.random.default_rng(3).uniform(size=(16, 8)))
    assert np.array_equal(like.batch(theta), plain.batch(theta))


def test_regions_that_leave_no_galaxy_are_one_line_naming_the_key():
    table = simulate(load_model_field(), 0)
    model = model_from_dict(_model(["circle(0, 0, 1000)"]), source="core.yaml")
    with pytest.raises(BayeswlInputError, match=r"core.yaml: likelihood.exclude_regions: .*no "
                       r"galaxy .*circle\(0.0, 0.0, 1000.0\)"):  # fmt: skip
        lk.build_likelihood(ModelSpace(model), table)


def load_model_field():
    from bayeswl.config import load_field

    return load_field(REPO / "runs/fields/baseline.yaml")
