# runs/sbc_nfw_main_two_subs.yaml (seed 1301: the same truths and catalogues, the whole Table-1
# prior) with 160 walks per new live point instead of 80 (the model ships 160 since 2026-12-25;
# docs/calibration.md, issue 26): the row of the shipped setting over the whole prior. Paired
# with the 80-walk run truth for truth (benchmarks/paired_posteriors.py).
name: sbc_nfw_main_two_subs_walks160
seed: 1301
field: fields/baseline.yaml
calibration: {truths: prior}
configs: {intrinsic: {}}
realisations: 200
models: [../models/nfw_main_two_subs.yaml]
model_overrides:
  sampler: {walks: 160}
