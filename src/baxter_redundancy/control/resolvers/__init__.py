"""Resolvers: a task, objectives and limits in, the joint-velocity command out.

:mod:`.resolver` (the abstract :class:`Resolver`), :mod:`.closed_form` (:class:`ClosedFormResolver`,
(3.3), compiled), :mod:`.buffer` (the command buffer and its public diagnostic slots). A QP resolver
(the next issue) consumes the same limits through :meth:`Limit.inequalities`.
"""

from baxter_redundancy.control.resolvers import buffer
from baxter_redundancy.control.resolvers.buffer import N_DIAG, CommandBuffer, Slot
from baxter_redundancy.control.resolvers.closed_form import ClosedFormResolver
from baxter_redundancy.control.resolvers.resolver import Resolver

__all__ = ["N_DIAG", "ClosedFormResolver", "CommandBuffer", "Resolver", "Slot", "buffer"]
