# Simulation-based calibration of the single-NFW model (the "no sub-halo" hypothesis of the
# profile comparison): every realisation draws the halo from models/nfw_main.yaml's own prior
# (Table 1: Gaussian sigma = 30" position, flat M200 in [0.5, 49] x 1e14 M_sun, flat c200 in
# [1, 10]), simulates the baseline field (intrinsic shapes only, every source at z = 1) and fits
# the same model. docs/calibration.md gives its result.
name: sbc_nfw_main
seed: 1303
field: fields/baseline.yaml
calibration: {truths: prior}
configs: {intrinsic: {}}
realisations: 200
models: [../models/nfw_main.yaml]
