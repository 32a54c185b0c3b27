# NFW main halo + two NFW sub-halos (the paper's Fig. 6): sub1 at (0, 49"), sub2 at (49, 49")
# (batch runs re-centre sub2's circle on (-49, 0) or (0, -49) per configuration); priors of the paper's
# Table 1 (Harvey et al. 2013): Gaussian sigma = 30" on (0, 0) for the main position, a flat 25"
# circle about (0, 49") for the sub-halo, flat masses and concentrations, and M_main > M_sub.
name: nfw_main_two_subs
z_lens: 0.6
cosmology: {name: FlatLambdaCDM, H0: 70, Om0: 0.3, Tcmb0: 0}
halos:
  main:
    profile: nfw
    x: gaussian(0, 30)
    y: gaussian(0, 30)
    m200: uniform(0.5e14, 49e14)
    c200: uniform(1, 10)
  sub1:
    profile: nfw
    position: circle(0, 49, 25)
    m200: uniform(0.5e13, 49e13)
    c200: uniform(1, 10)
  sub2:
    profile: nfw
    position: circle(49, 49, 25)
    m200: uniform(0.5e13, 49e13)
    c200: uniform(1, 10)
statements:
  - main.m200 > sub1.m200
  - main.m200 > sub2.m200
likelihood:
  form: exact           # probability of the observed shapes (calibrated); option7 = Lenstool/paper
  sigma_int: 0.3        # intrinsic ellipticity dispersion per component
  sigma_shape: 0.0      # shape-measurement error per component, added in quadrature
  z_source: 1.0         # all sources assumed at z = 1 (or: per_galaxy)
  exclude_members: false
sampler:
  method: static
  nlive: 200
  bound: multi
  sample: rwalk         # fixed explicitly: 'auto' would pick unif, ~15x slower here
  walks: 160            # steps per new live point; 80 leave the main halo's sigma up to 3% narrow on the paper range (docs/calibration.md)
  facc: 0.3             # target acceptance of a step (dynesty's default 0.5 takes shorter steps)
  queue_size: 40        # walks advanced together, one batched likelihood call per step
  dlogz: 0.5            # stop when the live points could raise ln Z by < 0.5 (docs/calibration.md)
  seed: 1
  checkpoint_every: 60
