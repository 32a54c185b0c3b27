# Fig. 8 (left): sub-halo (8e13) at 10"-100" north of an elliptical 8e14 main halo (epsilon 0.2,
# position angle 180 deg); intrinsic ellipticities, shape bias and p(z).
name: fig8_distance
seed: 81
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
  d010: {halos: {sub1: {y: 10}}}
  d020: {halos: {sub1: {y: 20}}}
  d030: {halos: {sub1: {y: 30}}}
  d040: {halos: {sub1: {y: 40}}}
  d050: {halos: {sub1: {y: 50}}}
  d060: {halos: {sub1: {y: 60}}}
  d070: {halos: {sub1: {y: 70}}}
  d080: {halos: {sub1: {y: 80}}}
  d090: {halos: {sub1: {y: 90}}}
  d100: {halos: {sub1: {y: 100}}}
masses: [8.0e14]
mass_ratio: 0.1
realisations: 100
recentre_priors: true
models: [../models/enfw_main_sub.yaml]
model_overrides:
  likelihood: {sigma_shape: 0.01}
