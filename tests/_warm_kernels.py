"""Compile numba's kernels into the on-disk cache before the test workers start.

``tests/conftest.py`` runs this file as two processes at once, ``drop`` and ``layout``, when
pytest-xdist runs the suite on two or more workers. On a fresh clone the cache is empty and
each worker would otherwise compile every kernel it meets on its own, the same kernels at the
same time; here the kernels are split in two groups compiled side by side, and the workers
load them from the cache. On a warm cache each process only loads (about a second).
"""

import sys
import tempfile
from pathlib import Path

import numpy as np

from auvpf.simulation import SimulationSettings, simulate, warm_up


def drop() -> None:
    """DROP-Sphere's five methods, controller and plant (:func:`auvpf.simulation.warm_up`),
    then three steps in a NetCDF grid (the grid samplers)."""
    warm_up()
    _three_steps(grid=True, navigation=False)


def layout() -> None:
    """The layout path (BlueROV2 Heavy), then three steps with the navigation filter."""
    from auvpf.vehicle import shipped_vehicle

    warm_up(shipped_vehicle("bluerov2_heavy"))
    _three_steps(grid=False, navigation=True)


def _three_steps(grid: bool, navigation: bool) -> None:
    """Three steps of the proposed method in a uniform NetCDF grid or a constant current,
    with the navigation filter or without."""
    from auvpf.controllers import make_controller
    from auvpf.currents import ConstantCurrent, load_current_field, write_sample_netcdf
    from auvpf.missions import Mission
    from auvpf.navigation import FilterNavigation
    from auvpf.sensors import load_sensor_suite
    from auvpf.vehicle import default_vehicle

    vehicle = default_vehicle()
    mission = Mission(np.array([[0.0, 0.0, 0.0], [3.0, 0.0, 0.5], [3.0, 3.0, 1.0]]),
                      name="warm-up")
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "uniform.nc"
        write_sample_netcdf(path, ConstantCurrent(0.01, -0.01), (43.2, 7.3),
                            x_m=np.arange(-20.0, 20.01, 5.0), y_m=np.arange(-20.0, 20.01, 5.0),
                            depth_m=(0.494, 30.0))
        field = load_current_field(path, origin=(43.2, 7.3)) if grid \
            else ConstantCurrent(0.01, -0.01)
        controller = make_controller("proposed", vehicle, mission=mission)
        nav = FilterNavigation(load_sensor_suite("typical"), mission.waypoints[0],
                               controller.dt, seed=0) if navigation else None
        simulate(vehicle, mission, controller, field,
                 settings=SimulationSettings(max_time_s=3 * controller.dt), navigation=nav)


if __name__ == "__main__":
    {"drop": drop, "layout": layout}[sys.argv[1]]()
