"""auvpf: energy-optimal 3D path following of AUVs under ocean currents."""

__version__ = "0.1.0"
