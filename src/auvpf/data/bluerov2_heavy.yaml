# BlueROV2 Heavy (Blue Robotics): eight T200 thrusters, four vectored horizontal at 45 deg and four
# vertical. Conventions as in drop_sphere.yaml (Fossen: NED; body x forward, y starboard, z down;
# added-mass derivatives negative; damping positive magnitudes).
# Sources:
#  [vB] M. von Benzon, F. F. Sorensen, E. Uth, J. Jouffroy, J. Liniger, S. Pedersen, "An Open-Source
#       Benchmark Simulator: Control of a BlueROV2 Underwater Robot", J. Mar. Sci. Eng. 10(12) 1898,
#       2022 (experimentally validated identification); values as in its open-source simulator.
#  [Wu] C.-J. Wu, "6-DoF Modelling and Control of a Remotely Operated Vehicle", Flinders University,
#       2018 (thruster positions, Table 4.2, from Blue Robotics' drawings).
#  [T200] Blue Robotics, "T200 Public Performance Data 10-20V, September 2019" (xlsx), the 16 V
#       sheet: force (kgf x 9.80665) and current (A) as extracted in the public repository
#       zehdari/talos-explained (public/data/electrical/t200.json). Power = 16 V x current.
# Linear damping: auvpf's plant has linear damping only; [vB] identifies D(nu) = D_l + D_nl |nu|.
# Each coefficient here is the secant D_l + D_nl |nu_0| at nu_0 = 0.25 m/s (translations) and
# 0.5 rad/s (rotations): the force at that speed is exact, below it the model over-damps, above
# it under-damps. (vB's D_l = 0 in sway, roll and yaw would leave those modes undamped here.)
name: BlueROV2 Heavy
parameters:
  m:       {value: 13.5,    unit: kg,        source: "[vB]"}
  W:       {value: 132.3,   unit: N,         source: "m g, g = 9.8 m/s^2 as auvpf"}
  B:       {value: 134.6036, unit: N,        source: "rho nabla g: nabla = 0.0134 m^3 [vB], sea water rho = 1025 kg/m^3 (the missions are at sea; [vB]'s pool was fresh water, 1000 kg/m^3, where the Heavy is 0.98 N heavy), g = 9.8: 2.3 N positively buoyant, as ROVs are trimmed"}
  I_x:     {value: 0.26,    unit: kg m^2,    source: "[vB]"}
  I_y:     {value: 0.23,    unit: kg m^2,    source: "[vB]"}
  I_z:     {value: 0.37,    unit: kg m^2,    source: "[vB]"}
  x_g:     {value: 0.0,     unit: m,         source: "[vB] (body origin at the centre of gravity)"}
  y_g:     {value: 0.0,     unit: m,         source: "[vB]"}
  z_g:     {value: 0.0,     unit: m,         source: "[vB]"}
  x_b:     {value: 0.0,     unit: m,         source: "[vB]"}
  y_b:     {value: 0.0,     unit: m,         source: "[vB]"}
  z_b:     {value: -0.01,   unit: m,         source: "[vB]: centre of buoyancy 10 mm above the centre of gravity"}
  X_udot:  {value: -6.36,   unit: kg,        source: "[vB]"}
  Y_vdot:  {value: -7.12,   unit: kg,        source: "[vB]"}
  Z_wdot:  {value: -18.68,  unit: kg,        source: "[vB]"}
  K_pdot:  {value: -0.189,  unit: kg m^2,    source: "[vB]"}
  M_qdot:  {value: -0.135,  unit: kg m^2,    source: "[vB]"}
  N_rdot:  {value: -0.222,  unit: kg m^2,    source: "[vB]"}
  X_u:     {value: 48.95,   unit: N s/m,     source: "[vB] 13.7 + 141 x 0.25 (secant at 0.25 m/s, see the header)"}
  Y_v:     {value: 54.25,   unit: N s/m,     source: "[vB] 0 + 217 x 0.25"}
  Z_w:     {value: 80.5,    unit: N s/m,     source: "[vB] 33.0 + 190 x 0.25"}
  K_p:     {value: 0.595,   unit: N m s/rad, source: "[vB] 0 + 1.19 x 0.5 (secant at 0.5 rad/s)"}
  M_q:     {value: 1.035,   unit: N m s/rad, source: "[vB] 0.8 + 0.47 x 0.5"}
  N_r:     {value: 0.75,    unit: N m s/rad, source: "[vB] 0 + 1.5 x 0.5"}
  hotel_load_W: {value: 0.0, unit: W,        source: "propulsion only, as the paper; set it for a real dive (the Heavy's electronics draw ~20-30 W)"}
# T200 at 16 V [T200]. The table's points (thrust N, power W = 16 V x current A) were taken from
# the published sheet at about every 5 N: forward 2.135/0.2 A, 5.026/0.6, 10.142/1.8, 15.079/3.5,
# 20.061/5.42, 25.266/7.7, 30.47/10.4, 35.363/12.79, 40.657/15.86, 45.594/19.13, 51.436/23.83 (full
# throttle); reverse 2.046/0.2, 5.026/0.8, 10.008/2.4, 15.257/5.0, 20.417/7.9, 25.31/11.2,
# 30.47/14.98, 35.185/18.74, 39.908/24.298 (full throttle), and (0, 0). auvpf interpolates the
# lower convex envelope of these points (a measured point above it, e.g. forward 30.47 N, is
# replaced by the chord) and the allocation weights each thruster by the least-squares fit
# alpha T^2 of the envelope. Bounds: the full-throttle thrusts, 51.4 N forward, 39.9 N reverse.
# The same T200 bounds and table on each thruster. Positions [Wu] (m, {b}); the horizontal
# thrusters 85 mm below the centre of gravity. Directions: the vectored frame, each horizontal
# thruster's axis at 45 deg to x_b with positive thrust forward; vertical thrusters push up.
# How eq. 4 is flown on this vehicle (ControllerSettings takes these where it leaves them unset).
# The energy-optimal speed through the water is 0.07-0.1 m/s in the Table I currents (up to
# 0.15 m/s), so the current is near the speed: crabbing for the path then turns the heading, not
# the course, by the LOS angle, and after each 60-deg corner of the inspection the Heavy closed on
# the next leg at about 0.03 m/s (mean 3D cross-track error 0.51-0.69 m, proposed and LOS). The
# crab for the LOS course, unfiltered, approaches at the LOS angle: 0.21-0.41 m (measured by
# auvpf on the inspection, the five Table I currents; docs/vehicles.md).
guidance:
  sideslip: course             # the crab for the LOS course (auvpf.controllers)
  crab_time_constant_s: 0.0    # no filter: the course, and so the crab, moves with y_e
thrusters:
  - name: h_front_starboard
    position_m: [0.156, 0.111, 0.085]
    direction: [0.7071067811865476, -0.7071067811865476, 0.0]
    T_min_N: -39.9
    T_max_N: 51.4
    power_table:
      thrust_N: [-39.908, -35.185, -30.47, -25.31, -20.417, -15.257, -10.008, -5.026, -2.046, 0.0, 2.135, 5.026, 10.142, 15.079, 20.061, 25.266, 30.47, 35.363, 40.657, 45.594, 51.436]
      power_W: [388.768, 299.84, 239.68, 179.2, 126.4, 80.0, 38.4, 12.8, 3.2, 0.0, 3.2, 9.6, 28.8, 56.0, 86.72, 123.2, 166.4, 204.64, 253.76, 306.08, 381.28]
    source: "[Wu] position, [T200] thrust and power"
  - name: h_front_port
    position_m: [0.156, -0.111, 0.085]
    direction: [0.7071067811865476, 0.7071067811865476, 0.0]
    T_min_N: -39.9
    T_max_N: 51.4
    power_table:
      thrust_N: [-39.908, -35.185, -30.47, -25.31, -20.417, -15.257, -10.008, -5.026, -2.046, 0.0, 2.135, 5.026, 10.142, 15.079, 20.061, 25.266, 30.47, 35.363, 40.657, 45.594, 51.436]
      power_W: [388.768, 299.84, 239.68, 179.2, 126.4, 80.0, 38.4, 12.8, 3.2, 0.0, 3.2, 9.6, 28.8, 56.0, 86.72, 123.2, 166.4, 204.64, 253.76, 306.08, 381.28]
    source: "[Wu] position, [T200] thrust and power"
  - name: h_aft_starboard
    position_m: [-0.156, 0.111, 0.085]
    direction: [0.7071067811865476, 0.7071067811865476, 0.0]
    T_min_N: -39.9
    T_max_N: 51.4
    power_table:
      thrust_N: [-39.908, -35.185, -30.47, -25.31, -20.417, -15.257, -10.008, -5.026, -2.046, 0.0, 2.135, 5.026, 10.142, 15.079, 20.061, 25.266, 30.47, 35.363, 40.657, 45.594, 51.436]
      power_W: [388.768, 299.84, 239.68, 179.2, 126.4, 80.0, 38.4, 12.8, 3.2, 0.0, 3.2, 9.6, 28.8, 56.0, 86.72, 123.2, 166.4, 204.64, 253.76, 306.08, 381.28]
    source: "[Wu] position, [T200] thrust and power"
  - name: h_aft_port
    position_m: [-0.156, -0.111, 0.085]
    direction: [0.7071067811865476, -0.7071067811865476, 0.0]
    T_min_N: -39.9
    T_max_N: 51.4
    power_table:
      thrust_N: [-39.908, -35.185, -30.47, -25.31, -20.417, -15.257, -10.008, -5.026, -2.046, 0.0, 2.135, 5.026, 10.142, 15.079, 20.061, 25.266, 30.47, 35.363, 40.657, 45.594, 51.436]
      power_W: [388.768, 299.84, 239.68, 179.2, 126.4, 80.0, 38.4, 12.8, 3.2, 0.0, 3.2, 9.6, 28.8, 56.0, 86.72, 123.2, 166.4, 204.64, 253.76, 306.08, 381.28]
    source: "[Wu] position, [T200] thrust and power"
  - name: v_front_starboard
    position_m: [0.12, 0.218, 0.0]
    direction: [0.0, 0.0, -1.0]
    T_min_N: -39.9
    T_max_N: 51.4
    power_table:
      thrust_N: [-39.908, -35.185, -30.47, -25.31, -20.417, -15.257, -10.008, -5.026, -2.046, 0.0, 2.135, 5.026, 10.142, 15.079, 20.061, 25.266, 30.47, 35.363, 40.657, 45.594, 51.436]
      power_W: [388.768, 299.84, 239.68, 179.2, 126.4, 80.0, 38.4, 12.8, 3.2, 0.0, 3.2, 9.6, 28.8, 56.0, 86.72, 123.2, 166.4, 204.64, 253.76, 306.08, 381.28]
    source: "[Wu] position, [T200] thrust and power"
  - name: v_front_port
    position_m: [0.12, -0.218, 0.0]
    direction: [0.0, 0.0, -1.0]
    T_min_N: -39.9
    T_max_N: 51.4
    power_table:
      thrust_N: [-39.908, -35.185, -30.47, -25.31, -20.417, -15.257, -10.008, -5.026, -2.046, 0.0, 2.135, 5.026, 10.142, 15.079, 20.061, 25.266, 30.47, 35.363, 40.657, 45.594, 51.436]
      power_W: [388.768, 299.84, 239.68, 179.2, 126.4, 80.0, 38.4, 12.8, 3.2, 0.0, 3.2, 9.6, 28.8, 56.0, 86.72, 123.2, 166.4, 204.64, 253.76, 306.08, 381.28]
    source: "[Wu] position, [T200] thrust and power"
  - name: v_aft_starboard
    position_m: [-0.12, 0.218, 0.0]
    direction: [0.0, 0.0, -1.0]
    T_min_N: -39.9
    T_max_N: 51.4
    power_table:
      thrust_N: [-39.908, -35.185, -30.47, -25.31, -20.417, -15.257, -10.008, -5.026, -2.046, 0.0, 2.135, 5.026, 10.142, 15.079, 20.061, 25.266, 30.47, 35.363, 40.657, 45.594, 51.436]
      power_W: [388.768, 299.84, 239.68, 179.2, 126.4, 80.0, 38.4, 12.8, 3.2, 0.0, 3.2, 9.6, 28.8, 56.0, 86.72, 123.2, 166.4, 204.64, 253.76, 306.08, 381.28]
    source: "[Wu] position, [T200] thrust and power"
  - name: v_aft_port
    position_m: [-0.12, -0.218, 0.0]
    direction: [0.0, 0.0, -1.0]
    T_min_N: -39.9
    T_max_N: 51.4
    power_table:
      thrust_N: [-39.908, -35.185, -30.47, -25.31, -20.417, -15.257, -10.008, -5.026, -2.046, 0.0, 2.135, 5.026, 10.142, 15.079, 20.061, 25.266, 30.47, 35.363, 40.657, 45.594, 51.436]
      power_W: [388.768, 299.84, 239.68, 179.2, 126.4, 80.0, 38.4, 12.8, 3.2, 0.0, 3.2, 9.6, 28.8, 56.0, 86.72, 123.2, 166.4, 204.64, 253.76, 306.08, 381.28]
    source: "[Wu] position, [T200] thrust and power"
