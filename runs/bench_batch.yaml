# A shrunk Fig. 3 study for `bayeswl bench batch` (throughput with 1 and 2 workers), with the
# shipped sampler settings of models/nfw_main_sub.yaml: 48 fits, 24 per worker, so that worker
# start-up (spawn, imports, loading the compiled kernels: ~2 s, against ~1.5 s per fit) is a
# few per cent of the 2-worker run (docs/performance.md).
name: bench_batch
seed: 3
field: fields/baseline.yaml
configs: {circular: {}}
masses: [4.0e14, 6.0e14, 8.0e14]
mass_ratio: 0.1
realisations: 16
models: [../models/nfw_main_sub.yaml]
recentre_priors: true
