# Simulation-based calibration of the PE-NFW (elliptical main halo) + NFW sub-halo model that the
# paper's Fig. 8 studies fit: every realisation draws its halos from models/enfw_main_sub.yaml's
# own prior (Table 1 positions, flat masses, concentrations, ellipticity and angle,
# M_main > M_sub), simulates the baseline field (intrinsic shapes only) and fits the same model.
# At the shipped settings its masses, concentrations and sub-halo position under-cover
# (docs/calibration.md): this run is the measure of any fix.
name: sbc_enfw_main_sub
seed: 1301
field: fields/baseline.yaml
calibration: {truths: prior}
configs: {intrinsic: {}}
realisations: 200
models: [../models/enfw_main_sub.yaml]
# 300 live points, the setting its results in docs/calibration.md were measured at (the model
# ships 600 since 2026-12-24, later); delete the next line to calibrate the shipped setting.
sampler: {nlive: 300}
