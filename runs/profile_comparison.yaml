# Profile comparison: the Fig. 5 catalogues with an NFW truth (circular) and with an SIE + SIS
# truth of the same masses (sie_truth), each fitted with NFW + NFW, SIE + SIS and NFW alone, for
# Bayes factors NFW vs SIE (does the true profile win?) and sub-halo vs none.
name: profile_comparison
seed: 5
field: fields/baseline.yaml
field_overrides:
  galaxies:
    redshift: {kind: smail, z_med: 1.0}   # p(z); the fit still assumes all sources at z = 1
  contaminants:
    shape_bias: 0.01   # additive bias, one constant per realisation
    pixel_noise: 0.01  # per-galaxy pixel noise
configs:
  circular: {}
  sie_truth:
    halos:
      main: {profile: sie, ellipticity: 0.0, angle: 0.0, concentration: null}
      sub1: {profile: sis, concentration: null}
masses: [1.0e14, 1.5e14, 2.0e14, 2.5e14, 3.0e14, 3.5e14, 4.0e14, 4.5e14, 5.0e14, 5.5e14, 6.0e14, 6.5e14, 7.0e14, 7.5e14, 8.0e14]   # main-halo M200c [M_sun]
mass_ratio: 0.1                  # every sub-halo has 10% of the main-halo mass
realisations: 100
recentre_priors: true            # position priors centred on the true (X-ray) positions
models: [../models/nfw_main_sub.yaml, ../models/sie_main_sub.yaml, ../models/nfw_main.yaml]
model_overrides:
  likelihood: {sigma_shape: 0.01}
