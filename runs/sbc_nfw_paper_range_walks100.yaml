# runs/sbc_nfw_paper_range_c.yaml (seed 2701, 1400 realisations: the same truths and catalogues)
# with 100 walks per new live point instead of the shipped 25: whether the sampler's measured
# ~2% share of the paper-range narrowness (docs/calibration.md, issue 26) is all that the
# pooled criteria see. Paired with the shipped-settings run by task, truth for truth.
name: sbc_nfw_paper_range_walks100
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
  sampler: {walks: 100}
