# Diagnostic of runs/sbc_sie_paper_range.yaml (docs/calibration.md, "SIE + SIS on the paper's
# mass range"): the same model with the main halo's ellipticity and angle fixed at 0 (a round
# isothermal main halo, q = 1), drawn and fitted, so that its five free parameters are the two
# halos' positions and masses. Whether the main halo's shortfall needs its shape parameters.
name: sbc_sie_paper_range_round
seed: 2505
field: fields/baseline.yaml
calibration: {truths: prior}
configs: {intrinsic: {}}
realisations: 400
models: [../models/sie_main_sub.yaml]
model_overrides:
  name: sie_main_sub_paper_range_round
  halos:
    main: {m200: uniform(1e14, 8e14), ellipticity: 0.0, angle: 0.0}
    sub1: {m200: uniform(1e13, 8e13)}
# 25 walks, the setting its results in docs/calibration.md were measured at (the model ships
# 100 since 2026-12-24, later); delete the next line to calibrate the shipped setting instead.
sampler: {walks: 25}
