"""The ``bayeswl`` command line: thin, it parses arguments, calls the layers and prints."""

from __future__ import annotations

import argparse
import json
import os
import signal
import sys
import threading
from pathlib import Path

from .errors import SEED_MAX, TERMINATION, BayeswlInputError, Terminated

USER_DESCRIPTION = """\
Bayesian weak-lensing astrometry of galaxy clusters (Harvey et al. 2013, "Dark Matter
Astrometry"): simulate shear catalogues of known clusters, fit halo models by nested sampling
(posteriors and evidences), run whole studies, and report how precisely and with what bias
halo positions are measured.

  bayeswl demo                                   the main job on an embedded default
  bayeswl simulate runs/fields/baseline.yaml --out cat.h5
  bayeswl fit cat.h5 --model models/nfw_main_sub.yaml --out fit.h5
  bayeswl summary fit.h5;  bayeswl report fit.h5 --out report/
  bayeswl batch runs/fig3_intrinsic.yaml --out fig3/;  bayeswl report fig3/ --out rep/

Survey catalogues in RA/Dec: add --columns MAP.yaml (docs/survey.md). Every command: -h."""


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


def _read_catalogue(a):
    """The catalogue of a command: a bayeswl catalogue, or with ``--columns`` a survey
    catalogue in RA/Dec (column map and centre from the file, ``--centre`` overriding)."""
    from .catalogue import read_catalogue

    if a.columns is None:
        for opt in ("centre", "cluster"):
            if getattr(a, opt) is not None:
                raise BayeswlInputError(
                    "only with --columns (a survey catalogue)", source="command line",
                    key=f"--{opt}", value=getattr(a, opt),
                )  # fmt: skip
        return read_catalogue(a.catalogue)
    from .realdata.clusters import load_sky_frame

    frame = load_sky_frame(a.columns, catalogue=a.catalogue, cluster=a.cluster, centre=a.centre)
    return read_catalogue(a.catalogue, sky=frame)


def _add_sky_options(s) -> None:
    s.add_argument(
        "--columns",
        default=None,
        metavar="MAP.yaml",
        help="read CATALOGUE as a survey catalogue in RA/Dec: a column-map file (columns, "
        "centre, field_size) or a cluster file (docs/survey.md)",
    )
    s.add_argument(
        "--centre",
        default=None,
        metavar="RA,DEC",
        help="tangent point in degrees (or '10h00m24s +2d12m'), overriding the file's",
    )
    s.add_argument("--cluster", default=None, help="which cluster of a cluster file")


def _cmd_plot_field(a) -> int:
    from .cosmology import LensGeometry, make_cosmology
    from .report.figures import observed_shear_map, shear_whiskers

    table = _read_catalogue(a)
    fitted = None
    if a.result:
        from .results import load_result

        fitted = load_result(a.result)
    truth = table.meta.get("truth")
    if not truth:
        observed_shear_map(table, out=a.out, result=fitted, title=Path(a.catalogue).name)
        print(f"{a.out}: binned observed shapes of {len(table)} galaxies")
        return 0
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
        result=fitted,
    )
    print(f"{a.out}: whisker map of {len(truth)} halo(s)")
    return 0


def _cmd_fit(a) -> int:
    from .fit import fit_catalogue

    for given, what in ((a.catalogue, "catalogue"), (a.model, "model file")):
        if os.path.realpath(a.out) == os.path.realpath(given):  # no error on a symlink loop
            raise BayeswlInputError(
                f"--out would overwrite the {what}", key="--out", value=a.out, source="command line"
            )
    table = _read_catalogue(a)
    model = _with_data_z_lens(_load_fit_model(a, table), table, a.z_lens)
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
        f"{a.out}: ln Z = {res.logz:.2f} ± {res.logzerr:.2f}, ln B vs no lens "
        f"{res.attrs['ln_b_vs_no_lens']:.1f}, ncall {res.attrs['ncall']}, "
        f"{res.attrs['runtime_s']:.1f} CPU-s"
    )
    for w in json.loads(res.attrs["warnings_json"]):
        print(f"bayeswl: warning: {w}", file=sys.stderr)
    return 0


def _load_fit_model(a, table):
    """The model of ``fit``; for a survey catalogue its RA/Dec priors are taken about the
    catalogue's centre (:func:`bayeswl.realdata.sky.resolve_sky_priors`)."""
    from .config import load_model, model_from_dict, read_yaml

    if a.columns is None:
        return load_model(a.model)
    from astropy.coordinates import SkyCoord

    from .realdata.sky import resolve_sky_priors

    raw = read_yaml(a.model)
    centre = SkyCoord(float(table.meta["centre_ra"]), float(table.meta["centre_dec"]), unit="deg")
    data = resolve_sky_priors(raw, centre, source=str(a.model))
    if data == raw:
        return load_model(a.model)
    return model_from_dict(data, source=str(a.model))


def _with_data_z_lens(model, table, z_lens: float | None):
    """The model at the lens redshift given with the data: ``--z-lens``, else a survey
    catalogue's column-map or cluster file; said in one line when it replaces the model's."""
    why = "--z-lens" if z_lens is not None else table.meta.get("z_lens_source")
    z = z_lens if z_lens is not None else (table.meta.get("z_lens") if why else None)
    if z is None:
        return model
    if table.meta.get("z_lens_source"):  # declared with a survey catalogue: --z-lens overrides
        table.meta["z_lens"] = float(z)
    if not 0 < z < 10:
        raise BayeswlInputError("must lie in (0, 10)", source="command line", key="--z-lens",
                                value=z)  # fmt: skip
    if abs(float(z) - model.z_lens) <= 1e-12:
        return model
    print(f"bayeswl: z_lens = {float(z):g} from {why} (the model file says {model.z_lens:g})",
          file=sys.stderr)  # fmt: skip
    return model.with_z_lens(float(z), why=why)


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
    from .batch.driver import run_batch
    from .batch.runspec import load_run

    run = load_run(a.run).shrink(realisations=a.realisations, masses=a.masses, configs=a.configs)
    run = run.with_likelihood_form(a.form)
    summary = run_batch(
        run,
        Path(a.out),
        workers=a.workers,
        dask=a.dask,
        scheduler=a.scheduler,
        progress=False if a.quiet else None,
        keep_catalogues=a.keep_catalogues,
        nlive=a.nlive,
        restart=a.restart,
    )
    print(
        f"{a.out}: {summary['done']}/{summary['total']} tasks done "
        f"({summary['ran']} run now, {summary['failed']} failed)"
    )
    return 0 if summary["failed"] == 0 and summary["done"] == summary["total"] else 1


def _cmd_status(a) -> int:
    from .batch.store import RunStore

    print(RunStore(Path(a.dir)).status_line())
    return 0


def _cmd_report(a) -> int:
    from .fileio import check_output

    one_fit = Path(a.dir).is_file()
    # default: RESULT_report/ beside a result file, DIR/report/ inside a run directory
    out = Path(a.out) if a.out else (
        Path(a.dir).with_name(Path(a.dir).stem + "_report") if one_fit else Path(a.dir) / "report"
    )  # fmt: skip
    if a.out is None:  # a given --out was checked with every other command's
        check_output(out, folder=True)
    if one_fit:
        from .report.fit_report import build_fit_report

        paths = build_fit_report(Path(a.dir), out)
    else:
        from .report.render import build_report

        paths = build_report(Path(a.dir), out)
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


def _cmd_make_survey_example(a) -> int:
    from .realdata.survey_example import make_survey_example

    path = make_survey_example(Path(a.out), seed=a.seed)
    print(f"{path}: column map of {Path(a.out) / 'survey.fits'} (truth in truth.yaml)")
    return 0


def _cmd_bench(a) -> int:
    from .bench import run_bench

    return run_bench(a.which, as_json=a.json, quick=a.quick)


class _OneLineParser(argparse.ArgumentParser):
    """Argument errors as one line, like every other bad input (``-h`` shows the usage)."""

    def error(self, message: str):
        self.exit(2, f"bayeswl: error: command line: {self.prog}: {' '.join(message.split())}\n")


def _int_in(lo: int, hi: int):
    """An argparse type: an integer from ``lo`` to ``hi``."""

    def parse(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
        if not lo <= v <= hi:
            raise argparse.ArgumentTypeError(f"must be from {lo} to {hi} (got {v})")
        return v

    parse.__name__ = "integer"
    return parse


def _add_scale_out_options(s: argparse.ArgumentParser) -> None:
    """Where a many-fit command runs: local processes, or a Dask cluster (docs/batch.md)."""
    s.add_argument("--workers", type=int, default=None, help="local processes (default: cores)")
    s.add_argument("--dask", choices=["local"], default=None, help="start a Dask LocalCluster")
    s.add_argument("--scheduler", default=None, help="address of an existing Dask scheduler")


def _parser_simulate(sub) -> None:
    s = sub.add_parser("simulate", help="simulate a shear catalogue of a field")
    s.add_argument("field", help="field YAML")
    s.add_argument("--out", required=True, help="catalogue (.h5 or .fits)")
    s.add_argument("--seed", type=_int_in(0, SEED_MAX), default=None,
                   help="override the field's seed")  # fmt: skip
    s.add_argument(
        "--realisation",
        type=_int_in(0, 10**9),
        default=0,
        help="noise realisation k (seeded from the field's seed and k)",
    )
    s.set_defaults(func=_cmd_simulate)


def _parser_plot_field(sub) -> None:
    s = sub.add_parser(
        "plot-field",
        help="whisker map: the true reduced shear of a simulated catalogue, or the binned "
        "observed shapes of a survey one",
    )
    s.add_argument(
        "catalogue", help="catalogue (.h5, .fits, .csv, .ecsv; a survey catalogue with --columns)"
    )
    s.add_argument("--out", required=True, help="PNG (a PDF is written beside it)")
    s.add_argument("--result", default=None, help="a fit of this catalogue: mark its positions")
    _add_sky_options(s)
    s.set_defaults(func=_cmd_plot_field)


def _parser_fit(sub) -> None:
    s = sub.add_parser("fit", help="fit a halo model to a catalogue by nested sampling")
    s.add_argument(
        "catalogue", help="catalogue (.h5, .fits, .csv, .ecsv; a survey catalogue with --columns)"
    )
    s.add_argument("--model", required=True, help="model YAML (halos, priors, likelihood, sampler)")
    s.add_argument("--out", required=True, help="result file (.h5)")
    s.add_argument("--seed", type=_int_in(0, SEED_MAX), default=None,
                   help="sampler seed (default: the model's)")  # fmt: skip
    s.add_argument("--nlive", type=_int_in(10, 100_000), default=None,
                   help="live points (default: the model's)")  # fmt: skip
    s.add_argument("--z-lens", type=float, default=None, dest="z_lens",
                   help="the cluster's redshift, replacing the model's (default: the column "
                   "map's z_lens for a survey catalogue, else the model's)")  # fmt: skip
    s.add_argument("--resume", action="store_true", help="continue an interrupted fit")
    s.add_argument("--quiet", action="store_true", help="no progress bar")
    _add_sky_options(s)
    s.set_defaults(func=_cmd_fit)


def _parser_summary(sub) -> None:
    s = sub.add_parser("summary", help="evidence, estimates and offsets of a result file")
    s.add_argument("result", help="result file (.h5) of bayeswl fit")
    s.add_argument("--json", action="store_true", help="print JSON instead of a table")
    s.set_defaults(func=_cmd_summary)


def _parser_compare(sub) -> None:
    s = sub.add_parser("compare", help="Bayes factors between result files or models of a run")
    s.add_argument("results", nargs="+", help="two result files, or one batch run directory")
    s.add_argument(
        "--models",
        nargs=2,
        default=None,
        metavar=("A", "B"),
        help="with a run directory: the two models to compare",
    )
    s.add_argument("--json", action="store_true", help="print JSON instead of text")
    s.set_defaults(func=_cmd_compare)


def _parser_demo(sub) -> None:
    s = sub.add_parser("demo", help="the README's main job: simulate → fit → report")
    s.add_argument("--out", default="out/demo", help="folder for everything the demo writes")
    s.add_argument("--fast", action="store_true", help="smaller nlive and study (for tests)")
    s.add_argument("--workers", type=int, default=None, help="processes for the study")
    s.set_defaults(func=_cmd_demo)


def _parser_batch(sub) -> None:
    s = sub.add_parser("batch", help="run a declared study (grid of fits), resumable")
    s.add_argument("run", help="run YAML")
    s.add_argument("--out", required=True, help="run directory")
    _add_scale_out_options(s)
    s.add_argument(
        "--realisations",
        type=int,
        default=None,
        help="override the run file's number of realisations",
    )
    s.add_argument("--masses", type=float, nargs="+", default=None, help="main M200 [M_sun]")
    s.add_argument("--configs", nargs="+", default=None, help="run only these configurations")
    s.add_argument(
        "--nlive",
        type=_int_in(10, 100_000),
        default=None,
        help="live points of every fit (default: each model's)",
    )
    s.add_argument(
        "--form",
        choices=["exact", "option7"],
        default=None,
        help="likelihood form of every model (default: each model's own, exact when unset)",
    )
    s.add_argument(
        "--keep-catalogues", action="store_true", help="also store every simulated catalogue"
    )
    s.add_argument(
        "--restart",
        action="store_true",
        help="the run's inputs changed: move the old results to superseded/ and start over",
    )
    s.add_argument("--quiet", action="store_true", help="no progress bar")
    s.set_defaults(func=_cmd_batch)


def _parser_status(sub) -> None:
    s = sub.add_parser("status", help="progress of a batch run directory")
    s.add_argument("dir", help="run directory of bayeswl batch")
    s.set_defaults(func=_cmd_status)


def _parser_report(sub) -> None:
    s = sub.add_parser(
        "report", help="figures and numbers of a batch run directory, or of one result file"
    )
    s.add_argument("dir", help="a run directory (a study) or a result file (one fit)")
    s.add_argument(
        "--out",
        default=None,
        help="folder for report.md/.html/.json and the figures (default: RESULT_report/ beside "
        "a result file, DIR/report/ in a run)",
    )
    s.set_defaults(func=_cmd_report)


def _parser_bulleticity(sub) -> None:
    s = sub.add_parser("bulleticity", help="fit real clusters and stack gas - DM offsets")
    s.add_argument("clusters", help="cluster file (YAML)")
    s.add_argument("--out", required=True, help="run directory (fits) with report/ inside")
    _add_scale_out_options(s)
    s.add_argument("--nlive", type=_int_in(10, 100_000), default=None,
                   help="live points of every fit")  # fmt: skip
    s.add_argument("--quiet", action="store_true", help="no progress bar")
    s.set_defaults(func=_cmd_bulleticity)


def _parser_make_bullet_sample(sub) -> None:
    s = sub.add_parser("make-bullet-sample", help="simulated clusters on the sky (FITS, RA/Dec)")
    s.add_argument("--out", required=True, help="folder for the FITS catalogues and clusters.yaml")
    s.add_argument("--n", type=_int_in(1, 100_000), default=30, help="number of clusters")
    s.add_argument("--offset", type=float, default=2.0, help="gas - DM radial offset [arcsec]")
    s.add_argument("--seed", type=_int_in(0, SEED_MAX), default=2013,
                   help="seed of the whole sample")  # fmt: skip
    s.set_defaults(func=_cmd_make_sample)


def _parser_make_survey_example(sub) -> None:
    s = sub.add_parser(
        "make-survey-example",
        help="a survey-format FITS catalogue (RA/Dec, calibration columns) of a known cluster",
    )
    s.add_argument("--out", required=True, help="folder for survey.fits, columns.yaml, truth.yaml")
    s.add_argument("--seed", type=_int_in(0, SEED_MAX), default=2026,
                   help="seed of the simulated field")  # fmt: skip
    s.set_defaults(func=_cmd_make_survey_example)


def _parser_bench(sub) -> None:
    s = sub.add_parser("bench", help="benchmarks: physics, likelihood, models, fit, batch, startup")
    s.add_argument(
        "which",
        nargs="?",
        default="all",
        choices=["all", "physics", "likelihood", "models", "fit", "batch", "startup"],
        help="which benchmark (default: all)",
    )
    s.add_argument("--json", action="store_true", help="print JSON instead of text")
    s.add_argument("--quick", action="store_true", help="fewer repeats")
    s.set_defaults(func=_cmd_bench)


def build_parser() -> argparse.ArgumentParser:
    from . import __version__

    p = _OneLineParser(prog="bayeswl", description=USER_DESCRIPTION,
                       formatter_class=argparse.RawDescriptionHelpFormatter)  # fmt: skip
    p.add_argument("--version", action="version", version=f"bayeswl {__version__}")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_OneLineParser)
    for add in (
        _parser_simulate,
        _parser_plot_field,
        _parser_fit,
        _parser_summary,
        _parser_compare,
        _parser_demo,
        _parser_batch,
        _parser_status,
        _parser_report,
        _parser_bulleticity,
        _parser_make_bullet_sample,
        _parser_make_survey_example,
        _parser_bench,
    ):
        add(sub)
    return p


#: commands whose --out is a file (the others' is a folder)
_FILE_OUTPUTS = {"simulate", "plot-field", "fit"}


#: the interruption waiting to be raised (see _on_signal), and the signal that asked for it
_PENDING: list[type[BaseException]] = []
_RECEIVED: list[int] = []


def _on_signal(signum, frame):
    """Ctrl-C or SIGTERM: raise KeyboardInterrupt or :class:`Terminated` where the process is.
    An exception raised inside a callback run from C (a weakref's, a ``__del__``: h5py runs
    them) would be printed and lost, so there it is raised again 50 ms later (SIGALRM) from
    wherever the process is then; loops check :data:`TERMINATION` as well."""
    if signum != signal.SIGALRM:
        _PENDING[:] = [KeyboardInterrupt if signum == signal.SIGINT else Terminated]
        _RECEIVED[:] = [signum]
        TERMINATION.set()
    if not _PENDING:
        return
    code = getattr(frame, "f_code", None)
    if code is not None and (code.co_filename.endswith("weakref.py") or code.co_name == "__del__"):
        signal.setitimer(signal.ITIMER_REAL, 0.05)
        return
    raise _PENDING.pop()


def main(argv: list[str] | None = None) -> int:
    try:
        args = build_parser().parse_args(argv)
    except SystemExit as exc:  # -h, --version, or an argument error (printed in one line)
        return int(exc.code or 0)
    main_thread = threading.current_thread() is threading.main_thread()
    previous = {}
    if main_thread:
        for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGALRM):
            if signal.getsignal(sig) is not signal.SIG_IGN:  # a background job ignores Ctrl-C
                previous[sig] = signal.signal(sig, _on_signal)
    try:
        return _main(args)
    finally:
        if main_thread:
            signal.setitimer(signal.ITIMER_REAL, 0)
            for sig, handler in previous.items():
                signal.signal(sig, handler)
            TERMINATION.clear()
            _PENDING.clear()
            _RECEIVED.clear()


def _main(args) -> int:
    try:
        if getattr(args, "workers", None) is not None and args.workers < 1:
            raise BayeswlInputError(
                "must be a positive integer", source="command line", key="--workers",
                value=args.workers,
            )  # fmt: skip
        if getattr(args, "out", None) is not None:
            from .fileio import check_output

            check_output(args.out, folder=args.command not in _FILE_OUTPUTS)
        return int(args.func(args) or 0)
    except BayeswlInputError as exc:
        print(f"bayeswl: error: {exc}", file=sys.stderr)
        return 2
    except (KeyboardInterrupt, Terminated) as exc:
        sigterm = _RECEIVED == [signal.SIGTERM] or (not _RECEIVED and isinstance(exc, Terminated))
        what = "SIGTERM" if sigterm else "Ctrl-C"
        again = " with --resume" if args.command == "fit" else ""
        print(f"bayeswl: interrupted ({what}); finished work is kept, rerun the same "
              f"command{again} to continue", file=sys.stderr)  # fmt: skip
        return 143 if sigterm else 130
    except BrokenPipeError:  # `bayeswl summary --json | head`: the reader left, not an error
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 0
    except OSError as exc:  # disk full, permission denied, ...: the system's reason, one line
        where = f"{exc.filename}: " if exc.filename else ""
        reason = exc.strerror or " ".join(str(exc).split())
        print(f"bayeswl: error: {where}{reason}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
