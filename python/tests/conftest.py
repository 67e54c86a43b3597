"""Shared locations for the tests: the project root, `../shared/data` beside
it (as the Rust tests find it), and the `ladcp` binary the CLI comparisons run."""

import os
import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
SHARED = Path(os.environ.get("LADCP_SHARED", ROOT.parent / "shared")) / "data"
EXAMPLE = ROOT / "fixtures" / "example" / "cruise.toml"


@pytest.fixture(scope="session")
def shared():
    if not SHARED.is_dir():
        pytest.fail(f"shared data not found at {SHARED} (set LADCP_SHARED)")
    return SHARED


@pytest.fixture(scope="session")
def ladcp_bin():
    """The `ladcp` binary: $LADCP_BIN, else target/release/ladcp built now by cargo."""
    given = os.environ.get("LADCP_BIN")
    if given:
        return Path(given)
    cargo = shutil.which("cargo")
    if cargo is None:
        pytest.fail("cargo not found: set LADCP_BIN to the ladcp binary")
    subprocess.run([cargo, "build", "--release", "-q", "-p", "ladcp"], cwd=ROOT, check=True)
    return ROOT / "target" / "release" / "ladcp"
