# Fig. 2: noise-free baseline (shear only), fitted with sigma = 0.01 as the paper did.
name: fig2_noisefree
seed: 2
field: fields/baseline_noisefree.yaml
configs: {circular: {}}
masses: [8.0e14]
mass_ratio: 0.1
realisations: 1
models: [../models/nfw_main_sub_noisefree.yaml]
recentre_priors: true
