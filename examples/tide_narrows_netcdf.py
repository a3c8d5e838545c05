"""Write the M2 tide of a channel with a narrows (examples/tide_narrows.yaml) as NetCDF.

The tide runs along the channel (north), in phase everywhere, ``v = -0.02 + a(x) cos(2 pi t
/ T_M2)`` m/s, with the amplitude ``a = 0.40`` m/s in the narrows (the middle third of the
4 km path, 1333-2667 m) and ``0.20`` m/s elsewhere: the same volume flux through a section
half as wide. The flood peaks at ``t = 0``. The file is CMEMS-like
(uo/vo, CF names, ``seconds since`` times), sampled every 50 m along the channel and every
10 min over three M2 periods from 2024-05-01T00:00:00Z. Plan and fly through it::

    python examples/tide_narrows_netcdf.py results/tide_narrows_m2.nc
    auvpf plan --mission examples/tide_narrows.yaml --current-field results/tide_narrows_m2.nc \
        --out results/plan_narrows
"""

from __future__ import annotations

import argparse
import os
import sys

import numpy as np

from auvpf.currents import GriddedCurrent, TangentPlane, make_grid_arrays, write_sample_netcdf
from auvpf.missions import resolve_mission
from auvpf.planning import M2_PERIOD_S

HERE = os.path.dirname(os.path.abspath(__file__))
START = "2024-05-01T00:00:00"
#: Along-channel amplitude of the M2 tide (m/s) outside and inside the narrows.
AMPLITUDE_MPS = (0.20, 0.40)
#: Ebb-going residual (m/s, north).
MEAN_MPS = -0.02


def narrows_field(length_m: float, origin) -> GriddedCurrent:
    """The channel's tide as a grid in the mission frame (north ``x`` along the path)."""
    x = np.arange(-200.0, length_m + 200.0 + 1.0, 50.0)
    y = np.array([-300.0, 300.0])
    z = np.array([0.494, 25.0])
    t = np.arange(0.0, 3.0 * M2_PERIOD_S + 600.0, 600.0)
    inside = (x > length_m / 3.0) & (x < 2.0 * length_m / 3.0)
    amplitude = np.where(inside, AMPLITUDE_MPS[1], AMPLITUDE_MPS[0])
    north = MEAN_MPS + amplitude[None, :] * np.cos(2.0 * np.pi * t[:, None] / M2_PERIOD_S)
    vel = np.zeros((len(t), len(z), len(x), len(y), 3))
    vel[..., 0] = north[:, None, :, None]
    return GriddedCurrent(make_grid_arrays(x, y, z, t, vel), TangentPlane(*origin))


def write_forecast(path: str) -> None:
    """Sample the narrows' tide on its grid and write it to ``path``."""
    mission = resolve_mission(os.path.join(HERE, "tide_narrows.yaml"))
    field = narrows_field(float(mission.path_length), mission.origin)
    g = field.arrays
    write_sample_netcdf(path, field, mission.origin, x_m=g.x_m, y_m=g.y_m, depth_m=g.z_m,
                        times_s=g.t_s, start_time=START)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("path", nargs="?", default=os.path.join("results",
                                                                "tide_narrows_m2.nc"))
    args = parser.parse_args(argv)
    os.makedirs(os.path.dirname(os.path.abspath(args.path)), exist_ok=True)
    write_forecast(args.path)
    print(f"wrote {args.path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
