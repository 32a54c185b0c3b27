# A shrunk Fig. 3 study for `bayeswl bench batch` (throughput with 1 and 2 workers), with the
# shipped sampler settings of models/nfw_main_sub.yaml: 24 fits, 12 per worker, so that worker
# start-up (spawn and imports, ~1.5 s) does not dominate the 2-worker scaling.
name: bench_batch
seed: 3
field: fields/baseline.yaml
configs: {circular: {}}
masses: [4.0e14, 6.0e14, 8.0e14]
mass_ratio: 0.1
realisations: 8
models: [../models/nfw_main_sub.yaml]
recentre_priors: true
