# A small sweep for the benchmark suite (auvpf.studies.throughput): 12 runs of the inspection
# mission with a current-estimate error, about 6 s of CPU.
name: throughput (small)
missions: [inspection]
methods: [proposed, los]
currents: [[0.0417, 0.0963]]
samples: 6
seed: 1
uncertainty:
  current_estimate: {bias_mps: 0.02, noise_mps: 0.01, time_constant_s: 60}
