# Fig. 7: SIE main halo and SIS sub-halo simulated, NFW + NFW fitted (profile misidentification).
name: fig7_sie
seed: 7
field: fields/baseline.yaml
field_overrides:
  galaxies:
    redshift: {kind: smail, z_med: 1.0}   # p(z); the fit still assumes all sources at z = 1
  contaminants:
    shape_bias: 0.01   # additive bias, one constant per realisation
    pixel_noise: 0.01  # per-galaxy pixel noise
  halos:
    main: {profile: sie, x: 0, y: 0, m200: 8.0e14, ellipticity: 0.0, angle: 0, replace: true}
    sub1: {profile: sis, x: 0, y: 49, m200: 8.0e13, replace: true}
configs:
  circular: {}
  e0.2_0deg:  {halos: {main: {ellipticity: 0.2, angle: 0}}}
  e0.2_45deg: {halos: {main: {ellipticity: 0.2, angle: 45}}}
  e0.2_90deg: {halos: {main: {ellipticity: 0.2, angle: 90}}}
masses: [1.0e14, 1.5e14, 2.0e14, 2.5e14, 3.0e14, 3.5e14, 4.0e14, 4.5e14, 5.0e14, 5.5e14, 6.0e14, 6.5e14, 7.0e14, 7.5e14, 8.0e14]   # main-halo M200c [M_sun]
mass_ratio: 0.1                  # every sub-halo has 10% of the main-halo mass
realisations: 100
recentre_priors: true            # position priors centred on the true (X-ray) positions
models: [../models/nfw_main_sub.yaml]
model_overrides:
  likelihood: {sigma_shape: 0.01}
