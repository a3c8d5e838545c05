# The paper's open question: how much of the proposed method's energy saving over LOS
# survives imperfect knowledge -- here all three errors together.
# Table I's cases (both missions, the five currents, proposed and LOS) x 50 Monte-Carlo
# samples = 1,000 runs; every method of a sample sees the same disturbances (paired).
# Run with: auvpf sweep studies/paper_uncertainty.yaml --out results/study_combined
name: "paper, all three errors together"
missions: [lawnmower, inspection]
methods: [proposed, los]
currents: [[0.0417, 0.0963], [0.0841, -0.1718], [-0.0342, -0.0678], [-0.0541, 0.1382], [0, 0]]
samples: 50
seed: 11
uncertainty:
  current_estimate: {bias_mps: 0.02, noise_mps: 0.01, time_constant_s: 60}
  position: {noise_m: 0.3, time_constant_s: 30, white_m: 0.05}
  model: {Z_w: 0.2, M_q: 0.2}
