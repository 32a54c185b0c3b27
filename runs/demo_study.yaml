# The small study of the README's main job: Fig. 3's circular configuration and Fig. 4's shape
# bias at three masses, a few realisations, NFW + NFW and NFW alone (for the Bayes factor).
name: demo_study
seed: 2013
field: fields/baseline.yaml
configs:
  intrinsic: {}
  shape_bias: {contaminants: {shape_bias: 0.01, pixel_noise: 0.01}}
masses: [2.0e14, 5.0e14, 8.0e14]
mass_ratio: 0.1
realisations: 3
models: [../models/nfw_main_sub.yaml, ../models/nfw_main.yaml]
recentre_priors: true
# a quick illustration, not the calibrated settings: fewer live points and walks than the
# models ship (docs/calibration.md), so its errors are a few per cent narrow
sampler: {nlive: 60, walks: 25}
