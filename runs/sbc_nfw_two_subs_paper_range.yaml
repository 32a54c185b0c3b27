# Simulation-based calibration of the two-sub-halo model (the paper's Fig. 6 fits) on the
# paper's mass range: the fitted mass priors are narrowed to the masses the paper simulates
# (Table 1: main 1-8 x 10^14, sub-halos 1-8 x 10^13 M_sun), so truths are drawn from, and
# fitted with, the same prior; every other prior is Table 1's (models/nfw_main_two_subs.yaml).
# docs/calibration.md compares it with the whole-prior run (runs/sbc_nfw_main_two_subs.yaml).
name: sbc_nfw_two_subs_paper_range
seed: 1302
field: fields/baseline.yaml
calibration: {truths: prior}
configs: {intrinsic: {}}
realisations: 150
models: [../models/nfw_main_two_subs.yaml]
model_overrides:
  name: nfw_main_two_subs_paper_range
  halos:
    main: {m200: uniform(1e14, 8e14)}
    sub1: {m200: uniform(1e13, 8e13)}
    sub2: {m200: uniform(1e13, 8e13)}
# 80 walks, the setting its results in docs/calibration.md were measured at (the model ships
# 160 since 2026-12-25); delete the next line to calibrate the shipped setting instead.
sampler: {walks: 80}
