"""Simulated HST-like shear catalogues of known clusters (the paper's Section 3.1).

Realisation ``k`` of a field with seed ``s`` draws from ``SeedSequence(s, spawn_key=(k,))``,
with one child stream per ingredient (positions, redshifts, shapes, bias, noise, members), so
realisation k alone equals realisation k of a batch, and switching one contaminant on leaves
the others' draws unchanged. Decisions beyond CONVENTIONS (``docs/conventions.md``): a galaxy
whose *observed* shape reaches |e| >= 1 (possible only through bias and pixel noise) is left out
of the catalogue, as a shape measurement would leave it out, and counted in the metadata
(``n_unmeasurable``); a field with ``galaxies.ellipticity: epsilon`` draws its intrinsic
shapes, bias and noise in ε, lenses them with the Möbius map, and stores e1, e2 (and
e1_int, e2_int) as χ with ``meta["ellipticity"] = "epsilon"`` and sigma_e in ε; cluster
members follow the projected mass of the first halo, drawn by its profile
(:meth:`~bayeswl.profiles.base.HaloProfile.sample_projected`: exact for a spherical NFW, a
polar grid of κ for any other).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import yaml
from astropy.table import Table

from . import __version__
from .config import ContaminantSpec, FieldConfig, GalaxySpec
from .cosmology import LensGeometry, make_cosmology
from .lensing import (
    epsilon_to_chi,
    halos_from_truth,
    lens_epsilon,
    lens_shape,
    total_kappa_gamma,
)
from .profiles import get_profile
from .redshifts import SMAIL_MEDIAN_OVER_ZSTAR, smail_distribution  # noqa: F401 (re-exported)

#: one child stream each; a new ingredient is appended (SeedSequence children are indexed, so
#: the earlier ones keep their draws)
_STREAMS = ("positions", "redshifts", "shapes", "bias", "noise", "members", "photoz")


def realisation_rngs(seed: int, realisation: int) -> dict[str, np.random.Generator]:
    """One independent generator per ingredient of realisation ``realisation``."""
    root = np.random.SeedSequence(seed, spawn_key=(realisation,))
    return {
        name: np.random.default_rng(child)
        for name, child in zip(_STREAMS, root.spawn(len(_STREAMS)), strict=True)
    }


def draw_intrinsic(rng: np.random.Generator, n: int, sigma: float) -> np.ndarray:
    """χ ellipticities with each component ~ N(0, σ); draws with |e| ≥ 1 are redrawn."""
    e = sigma * (rng.standard_normal(n) + 1j * rng.standard_normal(n))
    bad = np.abs(e) >= 1
    while bad.any():
        e[bad] = sigma * (rng.standard_normal(bad.sum()) + 1j * rng.standard_normal(bad.sum()))
        bad = np.abs(e) >= 1
    return e


def draw_spin2(rng: np.random.Generator, n: int, sigma: float) -> np.ndarray:
    """A ~ N(0, σ), ψ ~ U(0, π): the spin-2 offset A e^{2iψ} (bias, pixel noise), shape (n,)."""
    amp = sigma * rng.standard_normal(n)
    psi = rng.uniform(0.0, np.pi, n)
    return amp * np.exp(2j * psi)


def draw_noise(rng: np.random.Generator, n: int, sigma: float, form: str) -> np.ndarray:
    """Per-galaxy pixel noise, shape (n,): the paper's spin-2 form (:func:`draw_spin2`) or a
    2-D Gaussian of σ per component (``"gaussian"``)."""
    if form == "gaussian":
        return sigma * (rng.standard_normal(n) + 1j * rng.standard_normal(n))
    return draw_spin2(rng, n, sigma)


def observed_shapes(
    rng: dict[str, np.random.Generator],
    kappa: np.ndarray,
    gamma: np.ndarray,
    galaxies: GalaxySpec,
    contaminants: ContaminantSpec,
) -> tuple[np.ndarray, complex, np.ndarray]:
    """Intrinsic shapes, the realisation's additive bias and the observed shapes of sources
    lensed by total κ and γ (N,) (β applied), all in the field's convention (χ, or ε):
    intrinsic ~ N(0, σ_int) per component below |e| = 1, lensed, plus the bias and the
    per-galaxy noise. Uses the generators ``shapes``, ``bias`` and ``noise`` of
    :func:`realisation_rngs`; no galaxy is dropped here."""
    n = np.shape(kappa)[0]
    e_int = draw_intrinsic(rng["shapes"], n, galaxies.sigma_int)
    if galaxies.ellipticity == "epsilon":
        e_img = lens_epsilon(e_int, gamma / (1.0 - kappa))
    else:
        e_img = lens_shape(e_int, gamma, 1.0 - kappa)
    bias = draw_spin2(rng["bias"], 1, contaminants.shape_bias)[0]
    noise = draw_noise(rng["noise"], n, contaminants.pixel_noise, contaminants.noise_form)
    return e_int, bias, e_img + bias + noise


def sample_members(
    rng: np.random.Generator, n: int, main: dict, field_size: float, geometry: LensGeometry
) -> tuple[np.ndarray, np.ndarray]:
    """Positions of ``n`` members following the projected mass of the halo ``main`` (a truth
    entry: its profile and parameters; :meth:`~bayeswl.profiles.base.HaloProfile.sample_projected`),
    inside the square field of side ``field_size``."""
    half = field_size / 2.0
    x0, y0 = main["x"], main["y"]
    profile = get_profile(main["profile"])
    params = {k: v for k, v in main.items() if k != "profile"}
    r_max = np.hypot(half + abs(x0), half + abs(y0))
    xs, ys = np.empty(0), np.empty(0)
    while xs.size < n:
        m = 2 * (n - xs.size) + 16
        dx, dy = profile.sample_projected(rng, m, params, geometry, r_max)
        px, py = x0 + dx, y0 + dy
        keep = (np.abs(px) <= half) & (np.abs(py) <= half)
        xs, ys = np.concatenate([xs, px[keep]]), np.concatenate([ys, py[keep]])
    return xs[:n], ys[:n]


@dataclass(frozen=True)
class Simulator:
    """Simulates realisations of one field."""

    field: FieldConfig

    @property
    def geometry(self) -> LensGeometry:
        return LensGeometry(self.field.z_lens, make_cosmology(self.field.cosmology))

    def _sources(self, rng: dict, truth: dict, geo: LensGeometry):
        """Positions [arcsec] and true redshifts of the background galaxies (uniform over the
        field, Poisson in number unless the field fixes it; z fixed or Smail) followed by the
        cluster members (at z_lens, following the main halo's projected profile), and the
        number of background galaxies."""
        f = self.field
        gal = f.galaxies
        half = gal.field_size / 2.0
        n_bg = (
            int(rng["positions"].poisson(gal.n_expected))
            if gal.poisson
            else int(round(gal.n_expected))
        )
        x = rng["positions"].uniform(-half, half, n_bg)
        y = rng["positions"].uniform(-half, half, n_bg)
        if gal.redshift.kind == "fixed":
            z = np.full(n_bg, gal.redshift.z)
        else:
            z = smail_distribution(gal.redshift.z_med).rvs(size=n_bg, random_state=rng["redshifts"])
        n_mem = int(round(f.contaminants.member_fraction * n_bg))
        if n_mem:
            mx, my = sample_members(
                rng["members"], n_mem, next(iter(truth.values())), gal.field_size, geo
            )
            x, y = np.concatenate([x, mx]), np.concatenate([y, my])
            z = np.concatenate([z, np.full(n_mem, f.z_lens)])
        return x, y, z, n_bg

    def realisation(self, k: int = 0, *, seed: int | None = None) -> Table:
        """The catalogue of realisation ``k`` (the field's seed unless ``seed`` is given)."""
        f = self.field
        seed = f.seed if seed is None else int(seed)
        rng = realisation_rngs(seed, k)
        geo = self.geometry
        truth = f.truth()
        gal, con = f.galaxies, f.contaminants
        x, y, z, n_bg = self._sources(rng, truth, geo)
        n_mem = x.size - n_bg
        member = np.arange(x.size) >= n_bg
        beta = geo.beta(z)

        kappa, gamma = total_kappa_gamma(halos_from_truth(truth), x, y, beta, geo)
        kappa, gamma = kappa[0], gamma[0]
        epsilon = gal.ellipticity == "epsilon"
        e_int, bias, e_obs = observed_shapes(rng, kappa, gamma, gal, con)
        # a galaxy pushed to |e| >= 1 by bias and noise has no measurable shape: a real shape
        # catalogue does not contain it, so it is left out (and counted), deterministically,
        # unless the field keeps it (gaussian noise: the likelihood convolves with its σ)
        keep = (np.abs(e_obs) < 1) | (con.unmeasurable == "keep")
        n_dropped = int(np.sum(~keep))
        x, y, z, member = x[keep], y[keep], z[keep], member[keep]
        kappa, gamma, e_int, e_obs = kappa[keep], gamma[keep], e_int[keep], e_obs[keep]

        g = gamma / (1.0 - kappa)
        z_true = z
        if gal.redshift.photo_z_error > 0:
            scatter = gal.redshift.photo_z_error * (1.0 + z)
            z = z + scatter * rng["photoz"].standard_normal(z.size)
        if epsilon:  # the catalogue's e1, e2 are χ in every convention (CONVENTIONS)
            e_int, e_obs = epsilon_to_chi(e_int), epsilon_to_chi(e_obs)
        table = Table(
            {"x": x, "y": y, "z": z, "e1": e_obs.real, "e2": e_obs.imag, "e1_int": e_int.real,
             "e2_int": e_int.imag, "kappa": kappa, "g1": g.real, "g2": g.imag, "member": member}
        )  # fmt: skip
        if gal.redshift.photo_z_error > 0:
            table["z_true"] = z_true
        if con.noise_form == "gaussian":
            table["sigma_e"] = np.full(len(table), con.pixel_noise)
        for col, unit in (("x", "arcsec"), ("y", "arcsec")):
            table[col].unit = unit
        table.meta.update(
            {
                "field": f.name,
                "seed": seed,
                "realisation": int(k),
                "z_lens": f.z_lens,
                "n_background": n_bg,
                "n_members": n_mem,
                "n_unmeasurable": n_dropped,
                "shape_bias": [float(bias.real), float(bias.imag)],
                "truth": truth,
                "config_yaml": yaml.safe_dump(f.raw, sort_keys=False),
                "bayeswl_version": __version__,
                **({"ellipticity": "epsilon"} if epsilon else {}),
            }
        )
        return table


def simulate(field: FieldConfig, realisation: int = 0, *, seed: int | None = None) -> Table:
    """Convenience: :meth:`Simulator.realisation` of ``field``."""
    return Simulator(field).realisation(realisation, seed=seed)
