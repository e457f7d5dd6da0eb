"""Shared fixtures: the repository, the command line (built by cargo) and a
small config, so every test compares the package with the binary."""

import os
import pathlib
import subprocess

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
SMALL = ROOT / "examples" / "python" / "small.toml"


def cli(*args, check=True):
    """Runs the command line from the repository (cargo builds it if needed)."""
    cmd = ["cargo", "run", "--release", "-q", "--bin", "tractor-sweep", "--", *map(str, args)]
    p = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
    if check and p.returncode != 0:
        raise AssertionError(f"{' '.join(cmd)} failed:\n{p.stderr}")
    return p


@pytest.fixture(scope="session")
def small():
    return SMALL


@pytest.fixture(scope="session")
def cli_sweep(tmp_path_factory, small):
    """The CLI's sweep of the small config: (folder, header, rows as dicts)."""
    import csv

    out = tmp_path_factory.mktemp("cli") / "res"
    cli("sweep", "--config", small, "--out", out, "--backend", "cpu")
    with open(out / "sweep.csv", newline="") as f:
        reader = csv.reader(f)
        header = next(reader)
        rows = [dict(zip(header, r)) for r in reader]
    return out, header, rows


def gpu_required():
    """GPU-path tests run on the software adapters in CI and are never skipped there."""
    return os.environ.get("CI", "").lower() in ("1", "true", "yes")
