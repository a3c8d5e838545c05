# A small Monte-Carlo sweep: the inspection mission, both of the paper's methods, one current,
# a biased and noisy current estimate, 4 samples = 8 runs (about 10 s on 2 cores).
name: small sweep
missions: [inspection]
methods: [proposed, los]
currents: [[0.0417, 0.0963]]
samples: 4
seed: 7
uncertainty:
  current_estimate: {bias_mps: 0.02, noise_mps: 0.01, time_constant_s: 60}
