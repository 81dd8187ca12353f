"""Analyses on top of the kinematics.

Modules: :mod:`.search` (the global manipulability search, thesis chapter II
section 2), :mod:`.refine` (exact extremes and singularity naming), :mod:`.ik`
(inverse kinematics), :mod:`.selfmotion` (the self-motion manifold at a fixed pose).
"""
