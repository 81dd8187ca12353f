"""The simulated velocity mode's compiled kernels, now :mod:`baxter_redundancy.robots._command_kernels`
(the command check is shared by every backend); kept so that earlier imports still work."""

from baxter_redundancy.robots._command_kernels import NOT_FINITE, OK, PAST_LIMIT, check_command, integrate

__all__ = ["NOT_FINITE", "OK", "PAST_LIMIT", "check_command", "integrate"]
