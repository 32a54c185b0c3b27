"""The ``bayeswl`` command line: thin, it parses arguments, calls the layers and prints."""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

from .errors import BayeswlInputError

REPO = Path(__file__).resolve().parents[1]


def _cmd_simulate(a) -> int:
    from .catalogue import write_catalogue
    from .config import load_field
    from .simulate import simulate

    field = load_field(a.field)
    table = simulate(field, a.realisation, seed=a.seed)
    write_catalogue(table, a.out)
    print(
        f"{a.out}: {len(table)} galaxies ({table.meta['n_members']} members), field "
        f"{field.name}, seed {table.meta['seed']}, realisation {a.realisation}"
    )
    return 0


def _cmd_plot_field(a) -> int:
    from .catalogue import read_catalogue
    from .cosmology import LensGeometry, make_cosmology
    from .report.figures import shear_whiskers

    table = read_catalogue(a.catalogue)
    truth = table.meta.get("truth")
    if not truth:
        raise BayeswlInputError(
            "catalogue has no truth to draw (not simulated?)", source=a.catalogue, key="meta.truth"
        )
    import yaml

    cfg = yaml.safe_load(table.meta.get("config_yaml", "{}")) or {}
    geo = LensGeometry(float(table.meta["z_lens"]), make_cosmology(cfg.get("cosmology")))
    size = float((cfg.get("galaxies") or {}).get("field_size", 200.0))
    shear_whiskers(
        truth,
        geo,
        field_size=size,
        out=a.out,
        title=f"{table.meta.get('field', '')}: reduced shear at z_s = 1",
    )
    print(f"{a.out}: whisker map of {len(truth)} halo(s)")
    return 0


def _cmd_fit(a) -> int:
    from .catalogue import read_catalogue
    from .config import load_model
    from .fit import fit_catalogue

    for given, what in ((a.catalogue, "catalogue"), (a.model, "model file")):
        if Path(a.out).resolve() == Path(given).resolve():
            raise BayeswlInputError(
                f"--out would overwrite the {what}", key="--out", value=a.out, source="command line"
            )
    table = read_catalogue(a.catalogue)
    model = load_model(a.model)
    res = fit_catalogue(
        table,
        model,
        out=a.out,
        catalogue_path=a.catalogue,
        seed=a.seed,
        nlive=a.nlive,
        resume=a.resume,
        progress=None if not a.quiet else False,
    )
    print(
        f"{a.out}: ln Z = {res.logz:.2f} ± {res.logzerr:.2f}, ncall {res.attrs['ncall']}, "
        f"{res.attrs['runtime_s']:.1f} CPU-s"
    )
    return 0


def _cmd_summary(a) -> int:
    from .results import load_result
    from .summary import format_summary, summarise

    s = summarise(load_result(a.result))
    print(json.dumps(s, indent=2) if a.json else format_summary(s))
    return 0


def _cmd_compare(a) -> int:
    from .summary import compare_paths, format_compare

    c = compare_paths(a.results, models=a.models)
    print(json.dumps(c, indent=2) if a.json else format_compare(c))
    return 0


def _cmd_demo(a) -> int:
    from .demo import run_demo

    return run_demo(Path(a.out), fast=a.fast, workers=a.workers)


def _cmd_batch(a) -> int:
    from .batch.driver import run_batch_cli

    return run_batch_cli(a)


def _cmd_status(a) -> int:
    from .batch.store import RunStore

    print(RunStore(Path(a.dir)).status_line())
    return 0


def _cmd_report(a) -> int:
    from .report.render import build_report

    paths = build_report(Path(a.dir), Path(a.out))
    print(f"report: {paths['md']} ({paths['html']}, {paths['json']})")
    return 0


def _cmd_bulleticity(a) -> int:
    from .realdata.fit_clusters import run_bulleticity

    res = run_bulleticity(
        Path(a.clusters),
        Path(a.out),
        workers=a.workers,
        dask=a.dask,
        scheduler=a.scheduler,
        nlive=a.nlive,
        progress=False if a.quiet else None,
    )
    if res["stack"]:
        s = res["stack"]["ml"]
        print(
            f"{len(res['subhalos'])} sub-halos in {res['fits']['done']} clusters: "
            f'<b_r> = {s["b_r"]["weighted"]:+.2f} ± {s["b_r"]["weighted_err"]:.2f}" '
            f"({s['b_r']['significance']:.1f} sigma), <b_t> = {s['b_t']['weighted']:+.2f} ± "
            f'{s["b_t"]["weighted_err"]:.2f}" (ML); report in {Path(a.out) / "report"}'
        )
    return 0 if res["fits"]["failed"] == 0 else 1


def _cmd_make_sample(a) -> int:
    from .realdata.bullet_sample import make_sample

    path = make_sample(Path(a.out), n=a.n, offset=a.offset, seed=a.seed)
    print(f'{path}: {a.n} simulated clusters with a {a.offset}" radial offset')
    return 0


def _cmd_bench(a) -> int:
    from .bench import run_bench

    return run_bench(a.which, as_json=a.json, quick=a.quick)


def build_parser() -> argparse.ArgumentParser:
    from . import __version__

    p = argparse.ArgumentParser(prog="bayeswl", description=__doc__)
    p.add_argument("--version", action="version", version=f"bayeswl {__version__}")
    sub = p.add_subparsers(dest="command", required=True)

    s = sub.add_parser("simulate", help="simulate a shear catalogue of a field")
    s.add_argument("field", help="field YAML")
    s.add_argument("--out", required=True, help="catalogue (.h5 or .fits)")
    s.add_argument("--seed", type=int, default=None, help="override the field's seed")
    s.add_argument("--realisation", type=int, default=0)
    s.set_defaults(func=_cmd_simulate)

    s = sub.add_parser("plot-field", help="reduced-shear whisker map of a simulated catalogue")
    s.add_argument("catalogue")
    s.add_argument("--out", required=True, help="PNG")
    s.set_defaults(func=_cmd_plot_field)

    s = sub.add_parser("fit", help="fit a halo model to a catalogue by nested sampling")
    s.add_argument("catalogue")
    s.add_argument("--model", required=True)
    s.add_argument("--out", required=True, help="result file (.h5)")
    s.add_argument("--seed", type=int, default=None)
    s.add_argument("--nlive", type=int, default=None)
    s.add_argument("--resume", action="store_true", help="continue an interrupted fit")
    s.add_argument("--quiet", action="store_true", help="no progress bar")
    s.set_defaults(func=_cmd_fit)

    s = sub.add_parser("summary", help="evidence, estimates and offsets of a result file")
    s.add_argument("result")
    s.add_argument("--json", action="store_true")
    s.set_defaults(func=_cmd_summary)

    s = sub.add_parser("compare", help="Bayes factors between result files or models of a run")
    s.add_argument("results", nargs="+", help="two result files, or one batch run directory")
    s.add_argument("--models", nargs=2, default=None, metavar=("A", "B"))
    s.add_argument("--json", action="store_true")
    s.set_defaults(func=_cmd_compare)

    s = sub.add_parser("demo", help="the README's main job: simulate → fit → report")
    s.add_argument("--out", default="out/demo")
    s.add_argument("--fast", action="store_true", help="smaller nlive and study (for tests)")
    s.add_argument("--workers", type=int, default=None, help="processes for the study")
    s.set_defaults(func=_cmd_demo)

    s = sub.add_parser("batch", help="run a declared study (grid of fits), resumable")
    s.add_argument("run", help="run YAML")
    s.add_argument("--out", required=True, help="run directory")
    s.add_argument("--workers", type=int, default=None, help="local processes (default: cores)")
    s.add_argument("--dask", choices=["local"], default=None, help="start a Dask LocalCluster")
    s.add_argument("--scheduler", default=None, help="address of an existing Dask scheduler")
    s.add_argument("--realisations", type=int, default=None)
    s.add_argument("--masses", type=float, nargs="+", default=None, help="main M200 [M_sun]")
    s.add_argument("--configs", nargs="+", default=None)
    s.add_argument("--nlive", type=int, default=None)
    s.add_argument(
        "--form",
        choices=["exact", "option7"],
        default=None,
        help="likelihood form of every model (default: each model's own, exact when unset)",
    )
    s.add_argument("--keep-catalogues", action="store_true")
    s.add_argument(
        "--restart",
        action="store_true",
        help="the run's inputs changed: move the old results to superseded/ and start over",
    )
    s.add_argument("--quiet", action="store_true")
    s.set_defaults(func=_cmd_batch)

    s = sub.add_parser("status", help="progress of a batch run directory")
    s.add_argument("dir")
    s.set_defaults(func=_cmd_status)

    s = sub.add_parser("report", help="turn a batch run into figures and numbers")
    s.add_argument("dir")
    s.add_argument("--out", required=True)
    s.set_defaults(func=_cmd_report)

    s = sub.add_parser("bulleticity", help="fit real clusters and stack gas - DM offsets")
    s.add_argument("clusters", help="cluster file (YAML)")
    s.add_argument("--out", required=True)
    s.add_argument("--workers", type=int, default=None)
    s.add_argument("--dask", choices=["local"], default=None)
    s.add_argument("--scheduler", default=None)
    s.add_argument("--nlive", type=int, default=None)
    s.add_argument("--quiet", action="store_true")
    s.set_defaults(func=_cmd_bulleticity)

    s = sub.add_parser("make-bullet-sample", help="simulated clusters on the sky (FITS, RA/Dec)")
    s.add_argument("--out", required=True)
    s.add_argument("--n", type=int, default=30)
    s.add_argument("--offset", type=float, default=2.0, help="gas - DM radial offset [arcsec]")
    s.add_argument("--seed", type=int, default=2013)
    s.set_defaults(func=_cmd_make_sample)

    s = sub.add_parser("bench", help="benchmarks: physics, likelihood, models, fit, batch")
    s.add_argument(
        "which",
        nargs="?",
        default="all",
        choices=["all", "physics", "likelihood", "models", "fit", "batch"],
    )
    s.add_argument("--json", action="store_true")
    s.add_argument("--quick", action="store_true", help="fewer repeats")
    s.set_defaults(func=_cmd_bench)
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        if getattr(args, "workers", None) is not None and args.workers < 1:
            raise BayeswlInputError(
                "must be a positive integer", source="command line", key="--workers",
                value=args.workers,
            )  # fmt: skip
        return int(args.func(args) or 0)
    except BayeswlInputError as exc:
        print(f"bayeswl: error: {exc}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # `bayeswl summary --json | head`: the reader left, not an error
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 0


if __name__ == "__main__":
    sys.exit(main())
