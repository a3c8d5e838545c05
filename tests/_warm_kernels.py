"""Compile numba's kernels into the on-disk cache before the test workers start.

``tests/conftest.py`` runs this file as two processes at once when pytest-xdist runs the suite
on two or more workers (``conftest.WARM_UP_ORDERS``): ``drop layout`` (DROP-Sphere's
controller first) and ``plant layout drop`` (the kernels no controller calls first). On a fresh
clone the cache is empty, and the two vehicles' paths share most of their kernels (the QPs,
stage 1), so two processes compiling side by side would otherwise compile those twice at the
same time. Here a kernel is compiled by one process only: each compile takes a file lock named
after the function and its argument types (:func:`_compile_one_at_a_time`), and the process
that waited for the lock then loads what the other compiled from the cache. The workers load
everything from the cache. On a warm cache each process only loads (a few seconds).
"""

import fcntl
import hashlib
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


def plant() -> None:
    """The kernels that no controller calls: the plant of both vehicles (in a constant current
    and in a NetCDF grid, where every RK4 stage samples the grid) and the navigation filter.
    Called directly, so that one process compiles them while the other compiles a controller."""
    from auvpf.currents import ConstantCurrent
    from auvpf.navigation import FilterNavigation
    from auvpf.sensors import load_sensor_suite
    from auvpf.simulation import plant_step
    from auvpf.vehicle import default_vehicle, shipped_vehicle

    with tempfile.TemporaryDirectory() as folder:
        grid = _uniform_grid(Path(folder))
        for vehicle in (default_vehicle(), shipped_vehicle("bluerov2_heavy")):
            for field in (ConstantCurrent(0.01, -0.01), grid):
                plant_step(vehicle, np.zeros(12), np.zeros(vehicle.n_thrusters), field, 0.0, 0.1,
                           4)
    nav = FilterNavigation(load_sensor_suite("typical"), np.zeros(3), 0.1, seed=0)
    nav.observe(0.0, np.zeros(12), np.array([0.01, -0.01, 0.0]))


def _uniform_grid(folder: Path):
    """A uniform NetCDF current field in ``folder``, loaded as a grid."""
    from auvpf.currents import ConstantCurrent, load_current_field, write_sample_netcdf

    path = folder / "uniform.nc"
    write_sample_netcdf(path, ConstantCurrent(0.01, -0.01), (43.2, 7.3),
                        x_m=np.arange(-20.0, 20.01, 5.0), y_m=np.arange(-20.0, 20.01, 5.0),
                        depth_m=(0.494, 30.0))
    return load_current_field(path, origin=(43.2, 7.3))


def _three_steps(grid: bool, navigation: bool) -> None:
    """Three steps of the proposed method in a uniform NetCDF grid or a constant current,
    with the navigation filter or without."""
    from auvpf.controllers import make_controller
    from auvpf.currents import ConstantCurrent
    from auvpf.missions import Mission
    from auvpf.navigation import FilterNavigation
    from auvpf.sensors import load_sensor_suite
    from auvpf.vehicle import default_vehicle

    vehicle = default_vehicle()
    mission = Mission(np.array([[0.0, 0.0, 0.0], [3.0, 0.0, 0.5], [3.0, 3.0, 1.0]]),
                      name="warm-up")
    with tempfile.TemporaryDirectory() as folder:
        field = _uniform_grid(Path(folder)) if grid else ConstantCurrent(0.01, -0.01)
        controller = make_controller("proposed", vehicle, mission=mission)
        nav = FilterNavigation(load_sensor_suite("typical"), mission.waypoints[0],
                               controller.dt, seed=0) if navigation else None
        simulate(vehicle, mission, controller, field,
                 settings=SimulationSettings(max_time_s=3 * controller.dt), navigation=nav)


def _compile_one_at_a_time(lock_dir: Path) -> None:
    """Make every disk-cached numba compile in this process hold a file lock in ``lock_dir``,
    one per function and argument types, across numba's cache lookup, compile and save.

    A process that finds the lock taken waits, then finds the kernel in the cache. No
    deadlock: a process waits only at the deepest kernel it is compiling, for a kernel that the
    other is compiling, and two such waits would need a cycle in the call graph. This relies on
    numba's ``Dispatcher.compile(sig)``, ``_cache`` and ``overloads``; if they are not there,
    nothing is patched and the processes merely compile what they share twice.
    """
    try:
        from numba.core import sigutils
        from numba.core.caching import NullCache
        from numba.core.dispatcher import Dispatcher
    except ImportError:
        return
    original = getattr(Dispatcher, "compile", None)
    if original is None:
        return

    def compile(self, sig):
        cache = getattr(self, "_cache", None)
        if cache is None or isinstance(cache, NullCache):
            return original(self, sig)
        args, _ = sigutils.normalize_signature(sig)
        if tuple(args) in self.overloads:
            return original(self, sig)
        name = f"{self.py_func.__module__}.{self.py_func.__qualname__}{tuple(args)}"
        path = lock_dir / (hashlib.sha256(name.encode()).hexdigest()[:32] + ".lock")
        with open(path, "a") as handle:  # closing the file releases the lock
            fcntl.flock(handle, fcntl.LOCK_EX)
            return original(self, sig)

    Dispatcher.compile = compile


if __name__ == "__main__":
    # usage: _warm_kernels.py LOCK_DIR GROUP [GROUP ...]
    _compile_one_at_a_time(Path(sys.argv[1]))
    for group in sys.argv[2:]:
        {"drop": drop, "layout": layout, "plant": plant}[group]()
