# A tidal current, uniform in space: mean plus the M2 constituent (t = seconds since the start).
# v = mean + sum(amplitude * cos(2 pi t / period + phase)); north, east, down in m/s.
kind: tidal
mean_mps: [0.02, 0.03, 0.0]
constituents:
  - amplitude_mps: [0.08, 0.04, 0.0]
    period_s: 44714.0
    phase_deg: 0.0
