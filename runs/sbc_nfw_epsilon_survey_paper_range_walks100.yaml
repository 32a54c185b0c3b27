# runs/sbc_nfw_epsilon_survey_paper_range.yaml (seed 2502: the same truths and catalogues) at
# the walks the model ships since 2026-12-24 (later), 100 instead of 25: acceptance (c) of
# issue 25 at the shipped settings.
# Simulation-based calibration of the shipped NFW + NFW model on an epsilon-type survey
# catalogue (issue 25, acceptance (c)): the paper's mass range (fitted and drawn mass priors
# 1-8 x 10^14 and 1-8 x 10^13 M_sun), intrinsic shapes Gaussian in epsilon (0.26 per component,
# as KiDS and DES measure), Gaussian image-plane noise of 0.05 per component in epsilon, every
# source at z = 1. Each catalogue is written as a survey publishes it (RA/Dec, epsilon shapes
# carrying m = -0.02, per-galaxy responses R ~ N(0.9, 0.05) and additive biases c ~ N(0, 1e-3),
# lensfit weights 1/(sigma_n^2 + sigma_int^2)) and fitted as read back through its column map
# (bayeswl.realdata.survey_format): the likelihood takes sigma_n = sqrt(1/w - sigma_int^2).
name: sbc_nfw_epsilon_survey_paper_range_walks100
seed: 2502
field: fields/baseline.yaml
field_overrides:
  galaxies:
    ellipticity: epsilon
    sigma_int: 0.26
  contaminants:
    pixel_noise: 0.05
    noise_form: gaussian
  survey:
    m: -0.02
    response: 0.9
    response_scatter: 0.05
    c_scatter: 0.001
calibration: {truths: prior}
configs: {epsilon_survey: {}}
realisations: 200
models: [../models/nfw_main_sub.yaml]
model_overrides:
  name: nfw_main_sub_paper_range_epsilon_survey
  halos:
    main: {m200: uniform(1e14, 8e14)}
    sub1: {m200: uniform(1e13, 8e13)}
  likelihood: {sigma_int: 0.26}
sampler: {walks: 100}
