# The tidal current of the channel mission (examples/tide_channel.yaml): the M2 constituent,
# 0.3 m/s along the channel (north) and 0.03 m/s across it, on a weak ebb-going residual.
# t is seconds of the field's clock (t = 0: high water slack before the flood ... here the
# flood peaks at t = 0); v = mean + amplitude cos(2 pi t / period + phase), NED, m/s.
kind: tidal
mean_mps: [-0.02, 0.0, 0.0]
constituents:
  - amplitude_mps: [0.30, 0.03, 0.0]
    period_s: 44714.0     # M2: 12.42 h
    phase_deg: 0.0
