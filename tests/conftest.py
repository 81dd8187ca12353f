"""Shared fixtures: the arms, seeded generators, and the reference data location."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest
from hypothesis import settings

import baxter_redundancy as br

# CI runs a fixed, derandomised set of examples so that a run is reproducible; locally
# hypothesis explores new examples on every run. No deadline: kernels compile on first use.
settings.register_profile("ci", derandomize=True, deadline=None, print_blob=True)
settings.register_profile("dev", deadline=None)
settings.load_profile("ci" if os.environ.get("CI") else "dev")


def reference_dir() -> Path:
    """``shared/reference`` beside the checkout (or $BAXTER_REFERENCE_DIR)."""
    env = os.environ.get("BAXTER_REFERENCE_DIR")
    if env:
        return Path(env)
    return Path(__file__).resolve().parents[2] / "shared" / "reference"


@pytest.fixture(scope="session")
def urdf_path() -> Path:
    p = reference_dir() / "baxter_common" / "baxter_description" / "urdf" / "baxter.urdf"
    if not p.exists():
        pytest.fail(f"Baxter URDF not found at {p}; set BAXTER_REFERENCE_DIR to shared/reference")
    return p


@pytest.fixture(params=["left", "right"])
def arm(request: pytest.FixtureRequest) -> br.Arm:
    return br.baxter.arm(request.param)


@pytest.fixture
def left() -> br.Arm:
    return br.baxter.left_arm()


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(20261212)


def random_q(arm: br.Arm, rng: np.random.Generator, n: int, margin: float = 0.0) -> np.ndarray:
    """Uniform random configurations within the limits (shrunk by ``margin`` rad)."""
    return rng.uniform(arm.lower + margin, arm.upper - margin, size=(n, 7))
