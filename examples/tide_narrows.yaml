# A 4 km transit along a tidal channel at 5 m depth, through a narrows in its middle third
# (the M2 tide of examples/tide_narrows_netcdf.py). Waypoints are [x, y, z] in metres, NED:
# x north (along the channel), y east, z depth.
name: tide_narrows
waypoints:
  - [0, 0, 5]
  - [4000, 0, 5]
acceptance_radius_m: 2.0
lookahead_m: 2.0
origin: [48.38, -4.49]     # where the NetCDF field is placed on the globe
