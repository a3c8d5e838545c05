"""Write a small ocean-model-like current file: the flow around a spar, sampled CMEMS-style.

The steady potential flow around a vertical cylinder of radius 3 m at (7, 7) m (the spar the
paper's inspection mission circles), in a free stream of [0.0417, 0.0963] m/s (north, east),
sampled every 0.5 m on a 44 m x 44 m box at two depths and two times into a NetCDF file laid
out like a CMEMS product (``uo``/``vo`` with CF attributes on latitude, longitude, depth and
time axes), with the mission frame's origin at 43.2 N, 7.3 E. Inside the spar the current is
NaN (a structure, as land is in a model file). Run (the file goes to ``results/spar.nc`` by
default, which git ignores):

    python examples/spar_current.py results/spar.nc
    auvpf run --mission inspection --method proposed --current-field results/spar.nc \
        --origin 43.2,7.3

The file is about 100 kB; nothing is downloaded.
"""

import sys
from pathlib import Path

import numpy as np

from auvpf.currents import CylinderFlow, write_sample_netcdf

SPAR = CylinderFlow(free_stream_mps=(0.0417, 0.0963), center_m=(7.0, 7.0), radius_m=3.0)
ORIGIN = (43.2, 7.3)  # latitude, longitude (deg) of the mission frame's origin

path = Path(sys.argv[1] if len(sys.argv) > 1 else "results/spar.nc")
path.parent.mkdir(parents=True, exist_ok=True)
axis = np.arange(-15.0, 29.01, 0.5)  # m north and east of the origin
write_sample_netcdf(path, SPAR, ORIGIN, x_m=axis, y_m=axis, depth_m=(0.494, 40.0),
                    times_s=(0.0, 7200.0))
print(f"wrote {path}: the flow around a 3 m spar at (7, 7) m, origin {ORIGIN} deg")
