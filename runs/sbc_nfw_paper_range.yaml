# Simulation-based calibration of the shipped NFW + NFW model on the paper's mass range with
# intrinsic shapes only, every source at z = 1: the control of runs/sbc_nfw_noise_pz_paper_range.yaml,
# with the same seed, so the same truths (the fitted and drawn mass priors 1-8 x 10^14 and
# 1-8 x 10^13 M_sun; every other prior is Table 1's, models/nfw_main_sub.yaml).
name: sbc_nfw_paper_range
seed: 2501
field: fields/baseline.yaml
calibration: {truths: prior}
configs: {noise_pz: {}}   # the noisy run's configuration name: truths are drawn per configuration
realisations: 200
models: [../models/nfw_main_sub.yaml]
model_overrides:
  name: nfw_main_sub_paper_range
  halos:
    main: {m200: uniform(1e14, 8e14)}
    sub1: {m200: uniform(1e13, 8e13)}
  likelihood: {z_source: per_galaxy}
# 25 walks, the setting its results in docs/calibration.md were measured at (the model ships
# 100 since 2026-12-24, later); delete the next line to calibrate the shipped setting instead.
sampler: {walks: 25}
