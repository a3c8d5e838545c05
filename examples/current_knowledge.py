"""What the controller knows of a varying current: the current at the vehicle or its mean
over the rest of the active segment (``SimulationSettings(current_knowledge=...)``).

Eq. 8 of the paper assumes the current stays as it is until the next waypoint, which a tide
or the flow around a spar breaks. This script flies both missions with both of the paper's
methods in a tidal current and in the potential flow around a spar (a 3 m cylinder at the
centre of the inspection circle, and between two legs of the lawnmower), once with each kind
of knowledge, and prints energy, travel time and 3D cross-track error. Run:

    python examples/current_knowledge.py
"""

from auvpf.controllers import make_controller
from auvpf.currents import CylinderFlow, TidalCurrent
from auvpf.metrics import summarize
from auvpf.missions import get_mission
from auvpf.simulation import SimulationSettings, simulate
from auvpf.vehicle import default_vehicle

TIDE = TidalCurrent(mean_mps=(0.02, 0.03, 0.0), constituents=(
    {"amplitude_mps": (0.08, 0.04, 0.0), "period_s": 44714.0, "phase_deg": 0.0},))
FIELDS = {
    "tidal": {"lawnmower": TIDE, "inspection": TIDE},
    "spar": {"lawnmower": CylinderFlow((0.0417, 0.0963), (15.0, 15.0), 3.0),
             "inspection": CylinderFlow((0.0417, 0.0963), (7.0, 7.0), 3.0)},
}

vehicle = default_vehicle()
print(f"{'field':<6} {'mission':<10} {'method':<8} {'knowledge':<9} {'energy J':>9} "
      f"{'time s':>7} {'xtrack m':>8} {'done':>5}")
for field_name, by_mission in FIELDS.items():
    for mission_name, field in by_mission.items():
        mission = get_mission(mission_name)
        for method in ("proposed", "los"):
            for knowledge in ("local", "segment"):
                ctrl = make_controller(method, vehicle, mission=mission)
                s = summarize(simulate(vehicle, mission, ctrl, field, settings=SimulationSettings(
                    current_knowledge=knowledge)))
                time = "n/a" if s["travel_time_s"] is None else f"{s['travel_time_s']:.1f}"
                print(f"{field_name:<6} {mission_name:<10} {method:<8} {knowledge:<9} "
                      f"{s['energy_J']:9.1f} {time:>7} {s['cross_track_m']:8.4f} "
                      f"{'yes' if s['completed'] else 'no':>5}")
