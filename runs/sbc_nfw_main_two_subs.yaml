# Simulation-based calibration of the two-sub-halo model of the paper's Fig. 6: every
# realisation draws its three halos from models/nfw_main_two_subs.yaml's own prior (Table 1:
# main position ~ N(0, 30") per axis, sub-halos uniform in 25" circles about (0, 49") and
# (49, 49"), masses and concentrations flat, M_main > M_sub), simulates the baseline field
# (intrinsic shapes only) and fits the same model. At the shipped settings its 95% intervals
# cover less than nominal (docs/calibration.md): this run is the measure of any fix.
name: sbc_nfw_main_two_subs
seed: 1301
field: fields/baseline.yaml
calibration: {truths: prior}
configs: {intrinsic: {}}
realisations: 150
models: [../models/nfw_main_two_subs.yaml]
# 80 walks, the setting its results in docs/calibration.md were measured at (the model ships
# 160 since 2026-12-25); delete the next line to calibrate the shipped setting instead.
sampler: {walks: 80}
