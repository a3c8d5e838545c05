# A small survey near the sea floor: two 20 m legs at 8-10 m depth, joined by a descent.
# Waypoints are [x, y, z] in metres, NED: x north, y east, z depth (down, >= 0).
# WP_0 is where the vehicle starts (at rest, heading towards WP_1).
name: survey
waypoints:
  - [0, 0, 0]
  - [20, 0, 8]
  - [20, 8, 9]
  - [0, 8, 10]
acceptance_radius_m: 2.0   # a waypoint is reached within 2 m (the paper's rule)
lookahead_m: 2.0           # LOS lookahead Delta_h = Delta_v (the paper's value)
