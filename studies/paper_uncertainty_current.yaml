# The paper's open question: how much of the proposed method's energy saving over LOS
# survives imperfect knowledge -- here the current-estimate error.
# Table I's cases (both missions, the five currents, proposed and LOS) x 50 Monte-Carlo
# samples = 1,000 runs; every method of a sample sees the same disturbances (paired).
# Run with: auvpf sweep studies/paper_uncertainty_current.yaml --out results/study_current
name: "paper, current-estimate error"
missions: [lawnmower, inspection]
methods: [proposed, los]
currents: [[0.0417, 0.0963], [0.0841, -0.1718], [-0.0342, -0.0678], [-0.0541, 0.1382], [0, 0]]
samples: 50
seed: 11
uncertainty:
  current_estimate: {bias_mps: 0.02, noise_mps: 0.01, time_constant_s: 60}
