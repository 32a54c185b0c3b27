# Simulation-based calibration of the shipped NFW + NFW model with photometric redshifts
# (issue 25, acceptance (b)): acceptance (a) (the paper's mass range, Smail p(z) with z_med = 1,
# Gaussian image-plane noise 0.05 per component, galaxies with |e| >= 1 kept), with every
# catalogue's z a photo-z, z_true + N(0, 0.05 (1 + z_true)). The fit marginalises each galaxy's
# redshift over p(z | z_phot) ~ n(z) N(z_phot; z, 0.05 (1 + z)), n(z) the same Smail form, by
# Gauss quadrature in beta with 3 nodes per galaxy (likelihood.z_nodes; bayeswl.redshifts; its
# error against the whole z grid: benchmarks/sbc_diagnostics.py photoz, docs/survey.md).
name: sbc_nfw_photoz_paper_range
seed: 2503
field: fields/baseline.yaml
field_overrides:
  galaxies:
    redshift: {kind: smail, z_med: 1.0, photo_z_error: 0.05}
  contaminants:
    pixel_noise: 0.05
    noise_form: gaussian
    unmeasurable: keep
calibration: {truths: prior}
configs: {photoz: {}}
realisations: 200
models: [../models/nfw_main_sub.yaml]
model_overrides:
  name: nfw_main_sub_paper_range_photoz
  halos:
    main: {m200: uniform(1e14, 8e14)}
    sub1: {m200: uniform(1e13, 8e13)}
  likelihood:
    z_source: photometric
    photo_z_error: 0.05
    n_z: {kind: smail, z_med: 1.0}
