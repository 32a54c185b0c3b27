# Simulation-based calibration of the SIE (main halo) + SIS (sub-halo) model that the paper's
# Fig. 7 studies and the profile comparison fit: every realisation draws both halos from
# models/sie_main_sub.yaml's own prior (Table 1 positions, flat masses, ellipticity and angle,
# M_main > M_sub), simulates the baseline field (intrinsic shapes only) and fits the same model.
# docs/calibration.md gives its results (60 fits passed at 25 and 40 walks).
name: sbc_sie_main_sub
seed: 1301
field: fields/baseline.yaml
calibration: {truths: prior}
configs: {intrinsic: {}}
realisations: 200
models: [../models/sie_main_sub.yaml]
# 25 walks, the setting its results in docs/calibration.md were measured at (the model ships
# 100 since 2026-12-24, later); delete the next line to calibrate the shipped setting instead.
sampler: {walks: 25}
