"""The thesis experiments as data (validated configs, TOML files) and a runner that writes run folders."""

from baxter_redundancy.experiments.config import SCHEMA, load_toml, merged, validate
from baxter_redundancy.experiments.runner import RunFolder, first_contact, run_config, teach, write_results
from baxter_redundancy.experiments.thesis import obstacle_avoidance, singularity_avoidance

__all__ = [
    "SCHEMA",
    "RunFolder",
    "first_contact",
    "load_toml",
    "merged",
    "obstacle_avoidance",
    "run_config",
    "singularity_avoidance",
    "teach",
    "validate",
    "write_results",
]
