"""The interactive HTML report of runs, searches and self-motions (reads results, never computes kinematics)."""
