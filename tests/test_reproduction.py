"""docs/reproduction.md against its data and its runs.

The document's tables are made by benchmarks/reproduction_tables.py from docs/data/
reproduction.json; the cheap test checks that every table in the document is the one its data
give (a hand-edited number fails). The slow test reruns one cell of Fig. 4 under option 7 (the
circular configuration at 8×10¹⁴ M☉, its 30 realisations, the run file's seeds) and checks its
sub-halo δ against the document's within their errors.
"""

import json
import math

import pytest

from bayeswl.analysis.reproduction import comparison_summary, markdown_tables

from .conftest import REPO

DATA = REPO / "docs/data/reproduction.json"
DOC = REPO / "docs/reproduction.md"


def _summaries(figure: str) -> dict:
    return json.loads(DATA.read_text())[figure]


def test_every_table_of_the_document_is_made_from_its_data():
    data = json.loads(DATA.read_text())
    doc = DOC.read_text()
    assert data, "no figure in docs/data/reproduction.json"
    for figure, summaries in data.items():
        for s in summaries.values():
            s.pop("run_dir", None)
        assert markdown_tables(summaries) in doc, f"{figure}'s tables differ from its data"


def test_comparison_summary_counts_what_the_evidence_gets_right():
    """Four NFW-truth and two isothermal-truth catalogues fitted with NFW + NFW (A) and SIE + SIS
    (B): right is ln B > 0 for the NFW truth and ln B < 0 for the isothermal one; a sub-halo
    against none is right where ln B > 0. The numbers are counted by hand."""

    def pair(config, family, lnb, b_family):
        return {"config": config, "mass": 2e14, "ln_B": lnb, "true_family": family,
                "family_A": "nfw", "family_B": b_family}  # fmt: skip

    analysis = {
        "x_axis": "mass",
        "profile_comparison": {
            "sie_main_sub": {"A": "nfw_main_sub", "kind": "profile", "pairs": [
                *(pair("circular", "nfw", b, "isothermal") for b in (1.0, -1.0, 3.0, 5.0)),
                *(pair("sie_truth", "isothermal", b, "isothermal") for b in (-4.0, 0.5)),
            ]},
            "nfw_main": {"A": "nfw_main_sub", "kind": "sub-halo vs none", "pairs": [
                pair("circular", "nfw", b, "nfw") for b in (-0.5, 2.6, 0.1)
            ]},
        },
    }  # fmt: skip
    got = comparison_summary(analysis)
    nfw = got["sie_main_sub"]["cells"]["circular (nfw truth) @ 2e14"]
    assert nfw["n"] == 4 and nfw["right"] == pytest.approx([0.75, math.sqrt(0.75 * 0.25 / 4)])
    assert nfw["mean_ln_B"] == pytest.approx([2.0, math.sqrt(20 / 3) / 2])
    assert nfw["above_threshold"] == 0.5
    iso = got["sie_main_sub"]["cells"]["sie_truth (isothermal truth) @ 2e14"]
    assert iso["right"] == pytest.approx([0.5, 0.5 / math.sqrt(2)])
    sub = got["nfw_main"]["cells"]["circular (nfw truth) @ 2e14"]
    assert sub["right"][0] == pytest.approx(2 / 3)
    assert sub["above_threshold"] == pytest.approx(1 / 3)
    table = markdown_tables({"exact": {"x_axis": "mass", "halos": {}, "comparisons": got}})
    assert "| circular (nfw truth) @ 2e14 | 0.75 ± 0.22 [4] | +2.00 ± 1.29 | 0.50 |" in table


@pytest.mark.slow
def test_one_fig4_cell_reruns_to_the_documents_numbers(tmp_path):
    from bayeswl.analysis.reproduction import figure_summary, study_analysis
    from bayeswl.batch.driver import run_batch
    from bayeswl.batch.runspec import load_run

    run = load_run(REPO / "runs/fig4_shape_bias.yaml").shrink(
        realisations=30, masses=[8e14], configs=["circular"]
    )
    run_batch(run.with_likelihood_form("option7"), tmp_path / "out", progress=False)
    got = figure_summary(study_analysis(tmp_path / "out"))
    doc = _summaries("fig4")["option 7"]
    cell = "circular @ 8e14"
    for d in ("radial", "tangential"):
        ((m, e, n),) = got["halos"]["sub1"][d]["per_cell"].values()  # the run's one cell
        m0, e0, n0 = doc["halos"]["sub1"][d]["per_cell"][cell]
        assert n == n0 == 30
        assert abs(m - m0) <= 2 * math.hypot(e, e0) / math.sqrt(2)
        assert e == pytest.approx(e0, rel=0.3)
