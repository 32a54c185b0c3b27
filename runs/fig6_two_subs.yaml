# Fig. 6: two sub-halos; sub1 at (0, 49"), sub2 at (49, 49"), (-49, 0) or (0, -49"), each 10% of
# the main mass; intrinsic ellipticities, shape bias and p(z) as in Fig. 5.
name: fig6_two_subs
seed: 6
field: fields/baseline.yaml
field_overrides:
  galaxies:
    redshift: {kind: smail, z_med: 1.0}   # p(z); the fit still assumes all sources at z = 1
  contaminants:
    shape_bias: 0.01   # additive bias, one constant per realisation
    pixel_noise: 0.01  # per-galaxy pixel noise
configs:
  sub2_ne: {halos: {sub2: {profile: nfw, x: 49, y: 49, concentration: maccio08}}}
  sub2_w:  {halos: {sub2: {profile: nfw, x: -49, y: 0, concentration: maccio08}}}
  sub2_s:  {halos: {sub2: {profile: nfw, x: 0, y: -49, concentration: maccio08}}}
masses: [1.0e14, 1.5e14, 2.0e14, 2.5e14, 3.0e14, 3.5e14, 4.0e14, 4.5e14, 5.0e14, 5.5e14, 6.0e14, 6.5e14, 7.0e14, 7.5e14, 8.0e14]   # main-halo M200c [M_sun]
mass_ratio: 0.1                  # every sub-halo has 10% of the main-halo mass
realisations: 100
recentre_priors: true            # position priors centred on the true (X-ray) positions
models: [../models/nfw_main_two_subs.yaml]
model_overrides:
  likelihood: {sigma_shape: 0.01}
