"""Baxter's joint-velocity mode rules (thesis §1.3): now :mod:`baxter_redundancy.robots.velocity_mode`,
written once for every backend below them all; this module keeps the earlier imports working.

* :func:`check_command`: the plain check of one command against an arm's limits: finite,
  of the right shape, each joint speed capped at its maximum (Table 1.4), and rejected whole
  if any joint would pass its limit within the look-ahead ``horizon``. The ROS adapter calls
  it before it publishes; :class:`VelocityMode` calls it for the simulated backends.
* :class:`VelocityMode`: the rules with their state and events, per arm.

Example:
    >>> import numpy as np, baxter_redundancy as br
    >>> from baxter_redundancy.sim.velocity_mode import check_command
    >>> arm = br.baxter.left_arm()
    >>> c = check_command(arm.pose("neutral"), np.full(7, 3.0), 0.01, arm.lower, arm.upper,
    ...                   arm.velocity_limits, arm.joint_names)
    >>> c.accepted, float(c.command[0]), c.saturated
    (True, 2.0, 0)
"""

from baxter_redundancy.robots.velocity_mode import (
    ArmMode,
    CommandCheck,
    VelocityMode,
    check_command,
    command_events,
)

__all__ = ["ArmMode", "CommandCheck", "VelocityMode", "check_command", "command_events"]
