# A zig-zag climb: five legs of 15.8 m, each turning 143 deg from the last (sharp turns),
# climbing 2 m per leg from 12 m to 2 m depth. For comparing the methods' course
# transitions (eco plans its turns; see auvpf.turns).
# Waypoints are [x, y, z] in metres, NED: x north, y east, z depth (down, >= 0).
name: zigzag_climb
waypoints:
  - [0, 0, 12]
  - [15, 5, 10]
  - [0, 10, 8]
  - [15, 15, 6]
  - [0, 20, 4]
  - [15, 25, 2]
acceptance_radius_m: 2.0   # a waypoint is reached within 2 m (the paper's rule)
lookahead_m: 2.0           # LOS lookahead Delta_h = Delta_v (the paper's value)
