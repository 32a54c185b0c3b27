# Fig. 9: cluster-member contamination from 0 to 50% of the background count (members follow the
# main halo's projected NFW, sit at z_lens and are not lensed; the fit cannot tell them apart).
name: fig9_members
seed: 9
field: fields/baseline.yaml
field_overrides:
  galaxies:
    redshift: {kind: smail, z_med: 1.0}   # p(z); the fit still assumes all sources at z = 1
  contaminants:
    shape_bias: 0.01   # additive bias, one constant per realisation
    pixel_noise: 0.01  # per-galaxy pixel noise
configs:
  f00: {contaminants: {member_fraction: 0.0}}
  f10: {contaminants: {member_fraction: 0.1}}
  f20: {contaminants: {member_fraction: 0.2}}
  f30: {contaminants: {member_fraction: 0.3}}
  f40: {contaminants: {member_fraction: 0.4}}
  f50: {contaminants: {member_fraction: 0.5}}
masses: [8.0e14]
mass_ratio: 0.1
realisations: 100
recentre_priors: true
models: [../models/nfw_main_sub.yaml]
model_overrides:
  likelihood: {sigma_shape: 0.01, exclude_members: false}
