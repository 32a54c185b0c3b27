# A third, independent draw of runs/sbc_nfw_paper_range.yaml (seed 2701, 1400 realisations): the
# same model, priors and settings, to tell the ~1 point 95% shortfall of seeds 2501 and 2601
# from chance, with the prior control of each set of truths (docs/calibration.md).
name: sbc_nfw_paper_range_c
seed: 2701
field: fields/baseline.yaml
calibration: {truths: prior}
configs: {noise_pz: {}}
realisations: 1400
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
