"""A whole study as one labelled dataset (xarray), written by ``bayeswl report`` as netCDF.

Dimensions: ``config``, ``mass`` (main-halo M200 of the grid [M☉]), ``model``, ``realisation``,
``halo``, ``estimator``, ``direction`` (radial, tangential) and ``parameter``. Variables, NaN
where a task did not run or a model has no such halo or parameter:

* ``offset`` (config, mass, model, realisation, halo, estimator, direction) [arcsec]:
  r_meas − r_true along ê_r/ê_t (CONVENTIONS);
* ``posterior_std`` (…, halo, direction) [arcsec]; ``in68``, ``in95`` (…, halo, direction):
  1.0 where the truth is inside the central credible interval, 0.0 where not;
* ``logz``, ``logzerr``, ``ncall``, ``runtime_s`` (config, mass, model, realisation);
* ``halo_mass`` (…, halo) [M☉]: the halo's true M200;
* ``pit`` (…, parameter): the posterior CDF at the truth (simulation-based calibration).

Attributes: the bayeswl version and the run file (YAML text). A user slices it
(``ds.sel(config="circular", model="nfw_main_sub")``) and plots without reading result files.
"""

from __future__ import annotations

import math

import numpy as np
import xarray as xr

from .. import __version__
from ..estimators import ESTIMATORS
from .offsets import DIRECTIONS


def study_dataset(rows: list[dict], *, run_yaml: str = "") -> xr.Dataset:
    """The dataset of the task rows of :func:`bayeswl.analysis.study_numbers.collect`."""
    configs = sorted({r["config"] for r in rows})
    masses = sorted({r["mass"] for r in rows})
    models = sorted({r["model"] for r in rows})
    reals = sorted({r["realisation"] for r in rows})
    halos = sorted({h for r in rows for h in r["halos"]}, key=lambda h: (h != "main", h))
    params = sorted({p for r in rows for p in r["pit"]})
    task_shape = (len(configs), len(masses), len(models), len(reals))

    def index(r):
        return (configs.index(r["config"]), masses.index(r["mass"]) if not math.isnan(r["mass"])
                else 0, models.index(r["model"]), reals.index(r["realisation"]))  # fmt: skip

    offset = np.full((*task_shape, len(halos), len(ESTIMATORS), 2), np.nan)
    halo_mass = np.full((*task_shape, len(halos)), np.nan)
    std = np.full((*task_shape, len(halos), 2), np.nan)
    in68, in95 = np.full_like(std, np.nan), np.full_like(std, np.nan)
    scalars = {k: np.full(task_shape, np.nan) for k in ("logz", "logzerr", "ncall", "runtime_s")}
    pit = np.full((*task_shape, len(params)), np.nan)
    for r in rows:
        i = index(r)
        for k in scalars:
            scalars[k][i] = r[k]
        for p, v in r["pit"].items():
            pit[(*i, params.index(p))] = v
        for h, m in r["halo_mass"].items():
            if h in halos:
                halo_mass[(*i, halos.index(h))] = m
        for h, entry in r["halos"].items():
            jh = halos.index(h)
            for d, direction in enumerate(DIRECTIONS):
                for je, e in enumerate(ESTIMATORS):
                    offset[(*i, jh, je, d)] = entry["estimates"][e][direction]
                std[(*i, jh, d)] = entry["std"][direction]
                in68[(*i, jh, d)] = float(entry["in68"][direction])
                in95[(*i, jh, d)] = float(entry["in95"][direction])
    task = ("config", "mass", "model", "realisation")
    ds = xr.Dataset(
        {
            "offset": ((*task, "halo", "estimator", "direction"), offset, {"units": "arcsec"}),
            "posterior_std": ((*task, "halo", "direction"), std, {"units": "arcsec"}),
            "in68": ((*task, "halo", "direction"), in68),
            "in95": ((*task, "halo", "direction"), in95),
            "pit": ((*task, "parameter"), pit),
            "halo_mass": (
                (*task, "halo"),
                halo_mass,
                {"units": "solMass", "long_name": "true M200 of the halo"},
            ),  # fmt: skip
            **{k: (task, v) for k, v in scalars.items()},
        },
        coords={
            "config": configs,
            "mass": ("mass", np.asarray(masses, float), {"units": "solMass"}),
            "model": models,
            "realisation": reals,
            "halo": halos,
            "estimator": list(ESTIMATORS),
            "direction": list(DIRECTIONS),
            "parameter": params,
        },
        attrs={"bayeswl_version": __version__, "run_yaml": run_yaml},
    )
    return ds


def write_study(ds: xr.Dataset, path) -> None:
    """Write ``ds`` as netCDF-4 (HDF5, via h5netcdf) as the root of a DataTree, atomically."""
    from ..fileio import atomic_path

    with atomic_path(path) as tmp:
        xr.DataTree(dataset=ds).to_netcdf(tmp, engine="h5netcdf")
