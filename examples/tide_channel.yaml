# A 2.5 km transit along a tidal channel at 5 m depth, with one 18 deg bend: plan it with
#   auvpf plan --mission examples/tide_channel.yaml --current-field examples/tide_channel_m2.yaml
#              --vehicle examples/tide_channel_vehicle.yaml --out results/plan
# Waypoints are [x, y, z] in metres, NED: x north (along the channel), y east, z depth.
name: tide_channel
waypoints:
  - [0, 0, 5]
  - [1200, 0, 5]
  - [2400, 400, 5]
acceptance_radius_m: 2.0
lookahead_m: 2.0
origin: [48.38, -4.49]     # where the NetCDF version of the field is placed on the globe
