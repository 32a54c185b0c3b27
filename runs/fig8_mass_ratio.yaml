# Fig. 8 (right): M_sub / M_main from 0.1 to 1 for an 8e14 main halo (epsilon 0.2 at 180 deg).
# The sub-halo mass prior is widened to [0.5e13, 49e14] (Table 1's [0.5, 49]e13 would exclude the
# heavier sub-halos); the statement main.m200 > sub1.m200 stays.
name: fig8_mass_ratio
seed: 82
field: fields/baseline.yaml
field_overrides:
  galaxies:
    redshift: {kind: smail, z_med: 1.0}   # p(z); the fit still assumes all sources at z = 1
  contaminants:
    shape_bias: 0.01   # additive bias, one constant per realisation
    pixel_noise: 0.01  # per-galaxy pixel noise
  halos:
    main: {profile: pe_nfw, ellipticity: 0.2, angle: 180}
configs:
  q0.1: {mass_ratio: 0.1}
  q0.2: {mass_ratio: 0.2}
  q0.3: {mass_ratio: 0.3}
  q0.4: {mass_ratio: 0.4}
  q0.5: {mass_ratio: 0.5}
  q0.6: {mass_ratio: 0.6}
  q0.7: {mass_ratio: 0.7}
  q0.8: {mass_ratio: 0.8}
  q0.9: {mass_ratio: 0.9}
  q1.0: {mass_ratio: 1.0}
masses: [8.0e14]
realisations: 100
recentre_priors: true
models: [../models/enfw_main_sub.yaml]
model_overrides:
  halos: {sub1: {m200: "uniform(0.5e13, 49e14)"}}
  statements: [main.m200 >= sub1.m200]
  likelihood: {sigma_shape: 0.01}
