"""Tasks: what the tool must do, with its error, its Jacobian and its error feedback (4.3).

One module per family: :mod:`.task` (the abstract :class:`Task`), :mod:`.pose` (:class:`PoseTask`,
6D, and :class:`PositionTask`, 3D). A relative (two-arm) task, the pose of one tool in the frame
of the other, belongs in a module ``relative.py`` here: its Jacobian stacks both arms' columns
(m = 6, n = 14) and it implements the same :class:`Task` interface.
"""

from baxter_redundancy.control.tasks.pose import PoseTask, PositionTask
from baxter_redundancy.control.tasks.task import Task

__all__ = ["PoseTask", "PositionTask", "Task"]
