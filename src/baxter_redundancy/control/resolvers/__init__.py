"""Resolvers: a task, objectives and limits in, the joint-velocity command out.

:mod:`.resolver` (the abstract :class:`Resolver`), :mod:`.closed_form` (:class:`ClosedFormResolver`,
(3.3), compiled), :mod:`.maciejewski_klein` (:class:`MaciejewskiKleinResolver`, the 1985 baseline),
:mod:`.qp` (:class:`QPResolver`, NEO's QP, consuming :meth:`Limit.inequalities`), :mod:`.buffer`
(the command buffer and its public diagnostic slots).
"""

from baxter_redundancy.control.resolvers import buffer
from baxter_redundancy.control.resolvers.buffer import N_DIAG, CommandBuffer, Slot
from baxter_redundancy.control.resolvers.closed_form import ClosedFormResolver
from baxter_redundancy.control.resolvers.maciejewski_klein import MaciejewskiKleinResolver
from baxter_redundancy.control.resolvers.qp import QPResolver
from baxter_redundancy.control.resolvers.resolver import Resolver

__all__ = [
    "N_DIAG",
    "ClosedFormResolver",
    "CommandBuffer",
    "MaciejewskiKleinResolver",
    "QPResolver",
    "Resolver",
    "Slot",
    "buffer",
]
