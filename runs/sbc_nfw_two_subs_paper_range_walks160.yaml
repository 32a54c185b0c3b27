# runs/sbc_nfw_two_subs_paper_range.yaml (seed 1302: the same truths and catalogues) with 160
# walks per new live point instead of 80: the measurement that moved the two-sub-halo model to
# 160 walks (2026-12-25; docs/calibration.md, issue 26), and the row of the shipped setting.
# Paired with the 80-walk run truth for truth (benchmarks/paired_posteriors.py).
name: sbc_nfw_two_subs_paper_range_walks160
seed: 1302
field: fields/baseline.yaml
calibration: {truths: prior}
configs: {intrinsic: {}}
realisations: 200
models: [../models/nfw_main_two_subs.yaml]
model_overrides:
  name: nfw_main_two_subs_paper_range
  halos:
    main: {m200: uniform(1e14, 8e14)}
    sub1: {m200: uniform(1e13, 8e13)}
    sub2: {m200: uniform(1e13, 8e13)}
  sampler: {walks: 160}
