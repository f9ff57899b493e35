- steps_from: 0
  steps_to: 1600000
  wall_seconds: 4802.4
  machine: AMD EPYC, 2 cores
  torch_threads: 1
  device: cpu
