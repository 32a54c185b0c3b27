# runs/sbc_nfw_noise_pz_paper_range.yaml (seed 2501: the same truths and catalogues) at the
# walks the model ships since 2026-12-24 (later), 100 instead of 25: acceptance (a) of issue 25
# at the shipped settings.
# Simulation-based calibration of the shipped NFW + NFW model on a realistic catalogue (issue 25,
# acceptance (a)): the paper's mass range (fitted and drawn mass priors 1-8 x 10^14 and
# 1-8 x 10^13 M_sun), sources drawn from the Smail p(z) with z_med = 1 and fitted at their own
# z, and Gaussian image-plane measurement noise of 0.05 per component (CONVENTIONS: the form the
# exact likelihood convolves with; the catalogue's sigma_e column carries it to the fit).
# Galaxies pushed to |e| >= 1 by the noise are kept: their convolved probability is finite.
name: sbc_nfw_noise_pz_paper_range_walks100
seed: 2501
field: fields/baseline.yaml
field_overrides:
  galaxies:
    redshift: {kind: smail, z_med: 1.0}
  contaminants:
    pixel_noise: 0.05
    noise_form: gaussian
    unmeasurable: keep
calibration: {truths: prior}
configs: {noise_pz: {}}
realisations: 200
models: [../models/nfw_main_sub.yaml]
model_overrides:
  name: nfw_main_sub_paper_range_noise_pz
  halos:
    main: {m200: uniform(1e14, 8e14)}
    sub1: {m200: uniform(1e13, 8e13)}
  likelihood: {z_source: per_galaxy}
sampler: {walks: 100}
