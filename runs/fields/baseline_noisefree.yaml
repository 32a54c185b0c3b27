# The paper's baseline cluster (Harvey et al. 2013, Sec. 3.1, Fig. 1, Table 1):
# an NFW main halo of M200c = 8e14 M_sun at (0, 0) and an NFW sub-halo of 8e13 M_sun 49" north,
# both with the Maccio et al. (2008) concentration, at z = 0.6; an HST/ACS field of 200" x 200"
# with 80 background galaxies per arcmin^2 at z = 1, no noise at all (the paper's Fig. 2 test).
name: baseline_noisefree
seed: 20130601
z_lens: 0.6
cosmology: {name: FlatLambdaCDM, H0: 70, Om0: 0.3, Tcmb0: 0}
halos:
  main: {profile: nfw, x: 0, y: 0, m200: 8.0e14, concentration: maccio08}
  sub1: {profile: nfw, x: 0, y: 49, m200: 8.0e13, concentration: maccio08}
galaxies:
  density: 80          # background galaxies per arcmin^2
  field_size: 200      # arcsec, side of the square field
  poisson: false       # exactly round(density * area) = 889 galaxies
  sigma_int: 0.0       # noise-free: galaxies intrinsically circular
  redshift: {kind: fixed, z: 1.0}
contaminants:
  shape_bias: 0.0      # sigma of the additive bias amplitude, one constant per realisation
  pixel_noise: 0.0     # sigma of the per-galaxy noise amplitude
  member_fraction: 0.0 # cluster members as a fraction of the background count
