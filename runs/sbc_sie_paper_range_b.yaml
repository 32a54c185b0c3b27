# A second, independent draw of runs/sbc_sie_paper_range.yaml: the same model, priors, field and
# settings with another seed (2506), to tell a shortfall of seed 2504's 400 truths from a
# mechanism (docs/calibration.md, "SIE + SIS on the paper's mass range").
name: sbc_sie_paper_range_b
seed: 2506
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
