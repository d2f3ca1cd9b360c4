import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def run_cli(*args: str, cwd: str | os.PathLike | None = None) -> subprocess.CompletedProcess:
    """Run ``scmc-fab`` as a user would (a fresh interpreter), capturing output; the one way
    the tests start the command line."""
    return subprocess.run([sys.executable, "-m", "fabrication.cli", *args], capture_output=True,
                          text=True, cwd=cwd, timeout=600)


@pytest.fixture(scope="session")
def unduloid_16():
    from scmc.pipeline import generate_unduloid

    return generate_unduloid(0.3, (16, 16), 0.08)
