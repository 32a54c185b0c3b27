# Simulation-based calibration of the shipped SIE (main halo) + SIS (sub-halo) model on the
# paper's mass range (issue 26: every shipped model on the range where users are): the fitted
# and drawn mass priors narrowed to 1-8 x 10^14 and 1-8 x 10^13 M_sun as in
# runs/sbc_nfw_paper_range.yaml, every other prior models/sie_main_sub.yaml's (Table 1
# positions, flat ellipticity and angle, M_main > M_sub); the baseline field, intrinsic shapes
# only, every source at z = 1. docs/calibration.md gives its result.
name: sbc_sie_paper_range
seed: 2504
field: fields/baseline.yaml
calibration: {truths: prior}
configs: {intrinsic: {}}
realisations: 400
models: [../models/sie_main_sub.yaml]
model_overrides:
  name: sie_main_sub_paper_range
  halos:
    main: {m200: uniform(1e14, 8e14)}
    sub1: {m200: uniform(1e13, 8e13)}
# 25 walks, the setting its results in docs/calibration.md were measured at (the model ships
# 100 since 2026-12-24, later); delete the next line to calibrate the shipped setting instead.
sampler: {walks: 25}
