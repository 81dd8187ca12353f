"""Matplotlib figures built from result objects; they never compute kinematics.

Modules: :mod:`.arm3d` (3D arm postures and obstacles), :mod:`.control` (closed-loop
runs: w(t), paths, joints, obstacle distance), :mod:`.search` (the global search's
histogram, per-joint maps and extreme postures), :mod:`.selfmotion` (self-motion
manifolds, thesis Figures 2.1-2.3). Figures are returned, never shown.
"""
