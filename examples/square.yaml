# A 20 m square at a constant 5 m depth, flown once round: four 90 deg turns (the last one
# back at the start, WP_4 = WP_0). For comparing the methods' course transitions.
# Waypoints are [x, y, z] in metres, NED: x north, y east, z depth (down, >= 0).
name: square
waypoints:
  - [0, 0, 5]
  - [20, 0, 5]
  - [20, 20, 5]
  - [0, 20, 5]
  - [0, 0, 5]
  - [20, 0, 5]
acceptance_radius_m: 2.0   # a waypoint is reached within 2 m (the paper's rule)
lookahead_m: 2.0           # LOS lookahead Delta_h = Delta_v (the paper's value)
