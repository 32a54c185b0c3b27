# A second, independent draw of runs/sbc_nfw_paper_range.yaml: the same model, priors and
# settings with another seed (2601) and 400 realisations, to tell a shortfall of seed 2501's 200
# truths from chance (docs/history/calibration-log.md, "The paper-range shortfall, measured against
# importance-sampled posteriors").
name: sbc_nfw_paper_range_b
seed: 2601
field: fields/baseline.yaml
calibration: {truths: prior}
configs: {noise_pz: {}}
realisations: 400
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
