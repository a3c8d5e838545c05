"""The cases of Table I: which mission, which method, which current.

A :class:`Case` holds the objects it is run with (a :class:`~auvpf.missions.Mission` and a
:class:`~auvpf.currents.ConstantCurrent`), not names or float pairs to be looked up again.
Its :attr:`Case.key`, ``(mission name, method, current)``, is what a case is matched on
against the paper's table (:mod:`auvpf.experiments.paper`): the current is compared as a
:class:`~auvpf.currents.ConstantCurrent`, exactly, never rounded.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import NamedTuple

from ..currents import ConstantCurrent
from ..inputs import InputError, describe
from ..methods import METHODS
from ..missions import Mission, get_mission

#: The five constant currents ``[V_c^x, V_c^y]`` (m/s, NED) of Table I, in the paper's order.
TABLE1_CURRENTS: tuple[ConstantCurrent, ...] = (
    ConstantCurrent(0.0417, 0.0963), ConstantCurrent(0.0841, -0.1718),
    ConstantCurrent(-0.0342, -0.0678), ConstantCurrent(-0.0541, 0.1382),
    ConstantCurrent(0.0, 0.0))
#: The missions of Table I (built-in mission names).
TABLE1_MISSIONS: tuple[str, ...] = ("lawnmower", "inspection")
#: The methods of the paper's Table I: the proposed controller and the 3D LOS benchmark.
TABLE1_METHODS: tuple[str, ...] = ("proposed", "los")
#: Our methods beyond the paper (no paper values): ``eco``, the proposed method with
#: energy-aware course transitions (:class:`auvpf.controllers.EcoController`).
EXTENSION_METHODS: tuple[str, ...] = ("eco",)
#: What ``auvpf table1`` runs: the paper's methods, then ours.
TABLE1_ALL_METHODS: tuple[str, ...] = (*TABLE1_METHODS, *EXTENSION_METHODS)
#: The current of the paper's trajectory and energy figures (Figs. 3-5), m/s.
FIGURE_CURRENT = ConstantCurrent(0.0417, 0.0963)


class CaseKey(NamedTuple):
    """What a case is matched on: ``(mission name, method, current)``.

    ``current`` is a :class:`~auvpf.currents.ConstantCurrent`: two keys are equal when the
    components are the same floats (``-0.0 == 0.0``), with no rounding.
    """

    mission: str
    method: str
    current: ConstantCurrent

    @property
    def pair(self) -> tuple[str, ConstantCurrent]:
        """``(mission name, current)``: the two methods of one pair are compared for savings."""
        return self.mission, self.current


@dataclass(frozen=True, eq=False)
class Case:
    """One run of Table I.

    Cases compare by identity (a :class:`~auvpf.missions.Mission` holds an array and has no
    value equality); :attr:`key` compares by value.

    Attributes
    ----------
    mission : Mission
        The path to follow.
    method : str
        One of :data:`auvpf.controllers.METHODS` (``"proposed"``, ``"los"``).
    current : ConstantCurrent
        The constant current ``(V_c^x, V_c^y)`` (m/s, NED); the controller knows it exactly
        (the paper's setting).
    keep_result : bool
        Return the full :class:`~auvpf.simulation.SimulationResult` (with its log) from the
        worker, for figures. Only the figure current's cases set it, so that the logs of the
        other runs are not shipped between processes.

    Raises
    ------
    InputError
        ``mission`` is not a Mission, ``current`` not a ConstantCurrent, or ``method`` unknown.
    """

    mission: Mission
    method: str
    current: ConstantCurrent
    keep_result: bool = False

    def __post_init__(self):
        if not isinstance(self.mission, Mission):
            raise InputError("Case", "mission",
                             f"expected a Mission, got {describe(self.mission)}")
        if not isinstance(self.current, ConstantCurrent):
            raise InputError("Case", "current",
                             f"expected a ConstantCurrent, got {describe(self.current)}")
        if self.method not in METHODS:
            raise InputError("Case", "method", f"unknown method {self.method!r}; expected one "
                                               f"of {', '.join(METHODS)}")

    @property
    def key(self) -> CaseKey:
        """``(mission name, method, current)``, what the paper's table is joined on."""
        return CaseKey(self.mission.name, self.method, self.current)

    @property
    def current_xy(self) -> tuple[float, float]:
        """The current's components ``(V_c^x, V_c^y)`` (m/s, NED)."""
        return self.current.vx, self.current.vy

    @property
    def label(self) -> str:
        """``"lawnmower proposed [0.0417, 0.0963]"`` (the mission's name)."""
        return f"{self.mission.name} {self.method} {format_current(self.current)}"


def format_current(current: ConstantCurrent | Sequence[float]) -> str:
    """A current as the paper writes it: ``[0.0417, 0.0963]``, ``[0, 0]``."""
    xy = (current.vx, current.vy) if isinstance(current, ConstantCurrent) else current
    return "[" + ", ".join(f"{float(c):g}" for c in xy) + "]"


def as_current(current: ConstantCurrent | Sequence[float],
               source: str = "current") -> ConstantCurrent:
    """A :class:`~auvpf.currents.ConstantCurrent`, or a pair ``(V_c^x, V_c^y)`` (m/s) made one.

    Raises
    ------
    InputError
        Not a ConstantCurrent nor a pair of finite numbers.
    """
    if isinstance(current, ConstantCurrent):
        return current
    try:
        vx, vy = current
    except (TypeError, ValueError):
        raise InputError(source, "", f"expected a ConstantCurrent or a pair (VX, VY) in m/s, "
                                     f"got {describe(current)}") from None
    return ConstantCurrent(vx, vy)


def as_mission(mission: Mission | str) -> Mission:
    """A :class:`~auvpf.missions.Mission`, or one loaded by built-in name or from a file."""
    return mission if isinstance(mission, Mission) else get_mission(mission)


def table1_cases(currents: Iterable[ConstantCurrent | Sequence[float]] = TABLE1_CURRENTS,
                 missions: Iterable[Mission | str] = TABLE1_MISSIONS,
                 methods: Iterable[str] = TABLE1_METHODS,
                 figure_current: ConstantCurrent | Sequence[float] | None = FIGURE_CURRENT
                 ) -> list[Case]:
    """The cases of Table I in the paper's order: current, then mission, then method.

    Parameters
    ----------
    currents : iterable of ConstantCurrent or (float, float)
        Currents ``(V_c^x, V_c^y)`` (m/s).
    missions : iterable of Mission or str
        Missions, or built-in mission names / mission files (each loaded once; all cases of
        one mission share the object).
    methods : iterable of str
    figure_current : ConstantCurrent or (float, float) or None
        Cases at this current (exactly) keep their full result (``Case.keep_result``).

    Returns
    -------
    list of Case
    """
    currents = [as_current(c, "currents") for c in currents]
    missions = [as_mission(m) for m in missions]
    methods = tuple(methods)
    figure = None if figure_current is None else as_current(figure_current, "figure_current")
    return [Case(mission, method, current, keep_result=current == figure)
            for current in currents for mission in missions for method in methods]


def distinct_missions(cases: Iterable[Case]) -> list[Mission]:
    """The missions of ``cases`` (each object once), in order of first appearance."""
    return list({id(c.mission): c.mission for c in cases}.values())
