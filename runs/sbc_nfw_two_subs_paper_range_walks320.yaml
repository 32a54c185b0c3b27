# runs/sbc_nfw_two_subs_paper_range.yaml (seed 1302: the same truths and catalogues) at 320
# walks per new live point, the first 100 realisations: whether the shipped 160 are converged
# (2026-12-25; docs/history/calibration-log.md, issue 26). Paired with the 160-walk run truth
# for truth (benchmarks/paired_posteriors.py).
name: sbc_nfw_two_subs_paper_range_walks320
seed: 1302
field: fields/baseline.yaml
calibration: {truths: prior}
configs: {intrinsic: {}}
realisations: 100
models: [../models/nfw_main_two_subs.yaml]
model_overrides:
  name: nfw_main_two_subs_paper_range
  halos:
    main: {m200: uniform(1e14, 8e14)}
    sub1: {m200: uniform(1e13, 8e13)}
    sub2: {m200: uniform(1e13, 8e13)}
  sampler: {walks: 320}
