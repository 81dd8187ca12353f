"""The robot the controller talks to: the protocol, a simulated Baxter, trajectories, the runner."""

from baxter_redundancy.sim.baxter import COMMAND_TIMEOUT, SimulatedBaxter
from baxter_redundancy.sim.result import Result
from baxter_redundancy.sim.robot import Event, JointState, Robot
from baxter_redundancy.sim.runner import run
from baxter_redundancy.sim.trajectory import Circle, Line, PointToPoint, Reference, Trajectory, Waypoints

__all__ = [
    "COMMAND_TIMEOUT",
    "Circle",
    "Event",
    "JointState",
    "Line",
    "PointToPoint",
    "Reference",
    "Result",
    "Robot",
    "SimulatedBaxter",
    "Trajectory",
    "Waypoints",
    "run",
]
