"""Shared fixtures: the repository, and the `cavsim` command line built
from it (the independent truth the package is compared with)."""

import os
import pathlib
import shutil

import pytest

REPO = pathlib.Path(__file__).resolve().parents[2]
SCENARIOS = REPO / "scenarios"


@pytest.fixture(scope="session")
def cli() -> str:
    """The CLI: $CAVSIM_BIN, else the workspace's built binary; missing,
    the test fails (build it with `cargo build`)."""
    cands = [os.environ.get("CAVSIM_BIN")]
    cands += [str(REPO / "target" / p / "cavsim") for p in ("release", "debug")]
    for c in cands:
        if c and os.access(c, os.X_OK):
            return c
    found = shutil.which("cavsim")
    if found:
        return found
    pytest.fail("no cavsim binary: run `cargo build` (or set CAVSIM_BIN)")
