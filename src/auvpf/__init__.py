"""auvpf: energy-optimal 3D path following of AUVs under ocean currents."""

__version__ = "0.2.0"


def __getattr__(name):
    # the top-level conveniences, imported on first use (``import auvpf`` stays light)
    if name == "load_run":
        from .runlog import load_run

        return load_run
    raise AttributeError(f"module 'auvpf' has no attribute {name!r}")
