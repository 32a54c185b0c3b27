# The single-NFW model's calibration on the paper's mass range: runs/sbc_nfw_main.yaml with the
# fitted and drawn mass prior narrowed to 1-8 x 1e14 M_sun (docs/calibration.md).
name: sbc_nfw_main_paper_range
seed: 2503
field: fields/baseline.yaml
calibration: {truths: prior}
configs: {intrinsic: {}}
realisations: 200
models: [../models/nfw_main.yaml]
model_overrides:
  name: nfw_main_paper_range
  halos:
    main: {m200: uniform(1e14, 8e14)}
