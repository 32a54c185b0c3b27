# runs/sbc_enfw_paper_range.yaml (seed 1302: the same truths and catalogues) with 600 live
# points instead of the shipped 300: whether the live set's resolution of the posterior's tails
# is what leaves the PE-NFW + NFW posteriors a little too narrow on the paper's mass range
# (100 walks did not change them; docs/calibration.md, issue 26). Paired with the
# shipped-settings run by task, truth for truth.
name: sbc_enfw_paper_range_nlive600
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
  sampler: {nlive: 600}
