- steps_from: 0
  steps_to: 400000
  wall_seconds: 3241.2
  machine: AMD EPYC, 2 cores
  torch_threads: 1
  device: cpu
- steps_from: 400000
  steps_to: 1263040
  wall_seconds: 4774.3
  machine: AMD EPYC, 2 cores
  torch_threads: 1
  device: cpu
- steps_from: 1263040
  steps_to: 1335328
  wall_seconds: 447.7
  machine: AMD EPYC, 2 cores
  torch_threads: 1
  device: cpu
- steps_from: 1335328
  steps_to: 1600000
  wall_seconds: 1322.5
  machine: AMD EPYC, 2 cores
  torch_threads: 1
  device: cpu
