# Simulation-based calibration of the PE-NFW + NFW model (the paper's Fig. 8 fits) on the
# paper's mass range: the fitted priors of the main and sub-halo masses are narrowed to the
# masses the paper simulates (Table 1: 1-8 x 10^14 and 1-8 x 10^13 M_sun), so truths are drawn
# from, and fitted with, the same prior; every other prior is Table 1's (models/enfw_main_sub.yaml).
# Over the whole Table-1 prior (runs/sbc_enfw_main_sub.yaml, mostly clusters above 10^15 M_sun
# that strongly lens tens of the field's galaxies) the model under-covers in its masses;
# docs/calibration.md compares the two.
name: sbc_enfw_paper_range
seed: 1302
field: fields/baseline.yaml
calibration: {truths: prior}
configs: {intrinsic: {}}
realisations: 200
models: [../models/enfw_main_sub.yaml]
model_overrides:
  name: enfw_main_sub_paper_range
  halos:
    main: {m200: uniform(1e14, 8e14)}
    sub1: {m200: uniform(1e13, 8e13)}
# 300 live points, the setting its results in docs/calibration.md were measured at (the model
# ships 600 since 2026-12-24, later); delete the next line to calibrate the shipped setting.
sampler: {nlive: 300}
