# Simulation-based calibration of the shipped NFW + NFW model: every realisation draws its halos
# from the model's own prior (Table 1: main position ~ N(0, 30") per axis, sub-halo uniform in a
# 25" circle about (0, 49"), masses and concentrations flat, M_main > M_sub), simulates the
# baseline field (intrinsic shapes only) and fits the same model. The posterior CDF at the
# truth is then uniform for every parameter if the posteriors are calibrated (docs/calibration.md).
name: sbc_nfw_main_sub
seed: 1301
field: fields/baseline.yaml
calibration: {truths: prior}
configs: {intrinsic: {}}
realisations: 200
models: [../models/nfw_main_sub.yaml]
# 25 walks, the setting its results in docs/calibration.md were measured at (the model ships
# 100 since 2026-12-24, later); delete the next line to calibrate the shipped setting instead.
sampler: {walks: 25}
