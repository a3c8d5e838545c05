"""The proposed controller outside auvpf's simulator, as a vehicle's control loop would call it.

Each control period (0.1 s) the vehicle's navigation gives the state and the current estimate;
the controller returns the four thrusts. Here auvpf's plant stands in for the vehicle. Run:

    python examples/standalone_controller.py
"""

import time

import numpy as np

from auvpf.controllers import EnergyOptimalController, Segment
from auvpf.currents import ConstantCurrent
from auvpf.simulation import plant_step
from auvpf.vehicle import default_vehicle

vehicle = default_vehicle()
controller = EnergyOptimalController(vehicle)
current = ConstantCurrent(0.05, -0.02)             # m/s, north and east (the true current)
segment = Segment(np.array([0.0, 0.0, 0.0]), np.array([15.0, 5.0, 4.0]))  # WP_{i-1} -> WP_i (m)

# state = [x, y, z, phi, theta, psi, u_r, v_r, w_r, p, q, r]: NED position (m), Euler angles
# (rad), velocities relative to the water in the body frame (m/s, rad/s)
state = np.zeros(12)
state[5] = np.arctan2(5.0, 15.0)                  # heading towards the waypoint
controller.step(state, current.velocity(state[0:3], 0.0), segment)  # compiles once (cached)
controller.reset()

step_times = []
for k in range(600):                              # 60 s of control
    t = k * controller.dt
    estimate = current.velocity(state[0:3], t)    # the vehicle's current estimate (m/s, NED)
    start = time.perf_counter()
    out = controller.step(state, estimate, segment)
    step_times.append(time.perf_counter() - start)
    state = plant_step(vehicle, state, out.thrusts, current, t, controller.dt, substeps=4)

sp = out.setpoints
print(f"after 60 s: position {np.round(state[0:3], 2)} m, "
      f"u_r {state[6]:.3f} m/s (setpoint {sp.u_r:.3f}), pitch {np.degrees(state[4]):.1f} deg "
      f"(setpoint {np.degrees(sp.theta):.1f})")
print(f"thrusts {np.round(out.thrusts, 3)} N; controller step median "
      f"{1e6 * np.median(step_times):.0f} us")
