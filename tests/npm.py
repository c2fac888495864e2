"""The npm packages of ``tests/js`` (exact versions in ``package.json``, integrity hashes in
``package-lock.json``), installed there with ``npm ci`` on first use: it installs exactly the
lock or fails."""

from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path

import pytest

JS_DIR = Path(__file__).resolve().parent / "js"


def pinned(name: str) -> str:
    """The version of ``name`` that ``tests/js/package.json`` pins."""
    return json.loads((JS_DIR / "package.json").read_text())["dependencies"][name]


def npm_package(name: str, what: str, probe: str) -> Path:
    """``tests/js/node_modules/<name>`` at its pinned version, with the file ``probe`` in it;
    ``what`` (e.g. "the three.js test") names the user in the failure."""
    version = pinned(name)
    npm = shutil.which("npm")
    if npm is None or shutil.which("node") is None:
        pytest.fail(f"{'npm' if npm is None else 'node'} not found: {what} needs Node.js and npm "
                    f"(Debian packages nodejs and npm: apt-get install -y nodejs npm) to install {name}@{version}")
    root = JS_DIR / "node_modules" / name
    if not (root / "package.json").is_file() or json.loads((root / "package.json").read_text())["version"] != version:
        r = subprocess.run([npm, "ci", "--no-audit", "--no-fund", "--ignore-scripts"], cwd=JS_DIR,
                           capture_output=True, text=True, timeout=600)
        if r.returncode != 0 or not (root / probe).is_file():
            tail = " ".join((r.stdout + r.stderr).split())[-600:]
            pytest.fail(f"npm ci in {JS_DIR} could not install the npm package {name}@{version}: {tail}")
    return root
