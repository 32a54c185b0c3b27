# Fig. 4: + additive shape-measurement bias and pixel noise.
name: fig4_shape_bias
seed: 4
field: fields/baseline.yaml
field_overrides:
  contaminants:
    shape_bias: 0.01   # additive bias, one constant per realisation
    pixel_noise: 0.01  # per-galaxy pixel noise
configs:                         # the cartoon inset of Fig. 3: circular, and epsilon = 0.2 at 0/45/90 deg
  circular: {}
  e0.2_0deg:  {halos: {main: {profile: pe_nfw, ellipticity: 0.2, angle: 0}}}
  e0.2_45deg: {halos: {main: {profile: pe_nfw, ellipticity: 0.2, angle: 45}}}
  e0.2_90deg: {halos: {main: {profile: pe_nfw, ellipticity: 0.2, angle: 90}}}
masses: [1.0e14, 1.5e14, 2.0e14, 2.5e14, 3.0e14, 3.5e14, 4.0e14, 4.5e14, 5.0e14, 5.5e14, 6.0e14, 6.5e14, 7.0e14, 7.5e14, 8.0e14]   # main-halo M200c [M_sun]
mass_ratio: 0.1                  # every sub-halo has 10% of the main-halo mass
realisations: 100
recentre_priors: true            # position priors centred on the true (X-ray) positions
models: [../models/nfw_main_sub.yaml]
model_overrides:
  likelihood: {sigma_shape: 0.01}
