# Simulation-based calibration of the shipped NFW + NFW model on a realistic catalogue (issue 25,
# acceptance (a)): the paper's mass range (fitted and drawn mass priors 1-8 x 10^14 and
# 1-8 x 10^13 M_sun), sources drawn from the Smail p(z) with z_med = 1 and fitted at their own
# z, and Gaussian image-plane measurement noise of 0.05 per component (CONVENTIONS: the form the
# exact likelihood convolves with; the catalogue's sigma_e column carries it to the fit).
# Galaxies pushed to |e| >= 1 by the noise are kept: their convolved probability is finite.
name: sbc_nfw_noise_pz_paper_range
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
# 25 walks, the setting its results in docs/calibration.md were measured at (the model ships
# 100 since 2026-12-24, later); delete the next line to calibrate the shipped setting instead.
sampler: {walks: 25}
