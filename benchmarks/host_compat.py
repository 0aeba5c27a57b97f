"""Run the test suite against the oldest and the newest supported Ultralytics, each in a fresh virtual environment.

    python benchmarks/host_compat.py                       # the bounds in pyproject.toml: oldest, and newest on PyPI
    python benchmarks/host_compat.py --versions 8.4.150    # any others
    python benchmarks/host_compat.py --resolve-evolve      # also: boxmot[evolve]==25.0.0 beside akkf-plugin[tune]

Each version gets ``python -m venv``, ``pip install -e ".[all,test]" "ultralytics==<v>"`` and the README's test
command (``YOLO_OFFLINE=1 python -m pytest``; ``--fast`` adds ``-m "not slow"``). The venvs live under ``--root``
(default ``build/host_compat``) and are reused when they hold the right version. One table row per version: the
version, pytest's closing line, and the minutes it took. Exit status 1 when any version fails.
"""

from __future__ import annotations

import argparse
import json
import re
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def bounds() -> tuple[str, str]:
    """The lower bound of ``ultralytics`` in pyproject.toml and the newest release below its upper bound."""
    text = (REPO / "pyproject.toml").read_text()
    low, high = re.search(r'"ultralytics>=([\d.]+),<([\d.]+)"', text).groups()
    out = subprocess.run([sys.executable, "-m", "pip", "index", "versions", "ultralytics"], capture_output=True,
                         text=True, check=True).stdout
    listed = re.search(r"Available versions: (.*)", out).group(1).split(", ")
    key = lambda v: tuple(int(p) for p in v.split("."))  # noqa: E731
    newest = max((v for v in listed if re.fullmatch(r"[\d.]+", v) and key(low) <= key(v) < key(high)), key=key)
    return low, newest


def venv(root: Path, name: str) -> Path:
    """A fresh venv ``root/name``; returns its python."""
    path = root / name
    python = path / "bin" / "python"
    if not python.exists():
        subprocess.run([sys.executable, "-m", "venv", str(path)], check=True)
    return python


def run_version(root: Path, v: str, fast: bool) -> tuple[bool, str, float]:
    """Install the package with Ultralytics ``v`` into its venv and run the suite; (passed, closing line, min)."""
    start = time.time()
    python = venv(root, f"ultralytics-{v}")
    subprocess.run([str(python), "-m", "pip", "install", "-q", "-e", f"{REPO}[all,test]", f"ultralytics=={v}"],
                   check=True)
    ask = "from importlib.metadata import version; print(version('ultralytics'))"  # no import: no settings banner
    installed = subprocess.run([str(python), "-c", ask],
                               capture_output=True, text=True, check=True).stdout.strip()
    assert installed == v, f"asked for ultralytics {v}, the venv has {installed}"
    cmd = [str(python), "-m", "pytest", "-q", "-rf", "-p", "no:cacheprovider", *(["-m", "not slow"] if fast else [])]
    # its own settings folder: another release rewrites Ultralytics' settings.json, and the next run of the main
    # venv would print a "settings updated" banner into the output of the tests that read it
    env = {**_env(), "YOLO_OFFLINE": "1", "YOLO_CONFIG_DIR": str(python.parents[1] / "ultralytics-config")}
    proc = subprocess.run(cmd, cwd=REPO, capture_output=True, text=True, env=env)
    lines = [ln for ln in proc.stdout.splitlines() if re.search(r"\d+ (passed|failed)", ln)]
    for failed in (ln for ln in proc.stdout.splitlines() if ln.startswith("FAILED ")):
        print(f"  ultralytics {v}: {failed[:200]}", flush=True)
    return proc.returncode == 0, lines[-1].strip("= ") if lines else proc.stdout[-500:], (time.time() - start) / 60


def _env() -> dict[str, str]:
    import os

    return {k: v for k, v in os.environ.items() if not k.startswith(("VIRTUAL_ENV", "PYTHONPATH"))}


def resolve_evolve(root: Path) -> dict[str, str]:
    """What pip picks for ``boxmot[evolve]==25.0.0`` beside ``akkf-plugin[tune]`` (a dry run in a fresh venv)."""
    python = venv(root, "resolve-evolve")
    report = root / "resolve-evolve.json"
    subprocess.run([str(python), "-m", "pip", "install", "-q", "--dry-run", "--report", str(report),
                    "boxmot[evolve]==25.0.0", f"{REPO}[tune]"], check=True)
    installs = json.loads(report.read_text())["install"]
    picked = {i["metadata"]["name"].lower(): i["metadata"]["version"] for i in installs}
    return {k: picked[k] for k in ("akkf-plugin", "boxmot", "ultralytics", "optuna", "ray") if k in picked}


def main() -> int:
    """Run the versions, print the table; 1 when any fails."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--versions", nargs="+", help="Ultralytics versions (default: the supported bounds)")
    ap.add_argument("--root", type=Path, default=REPO / "build" / "host_compat")
    ap.add_argument("--fast", action="store_true", help='only the tests not marked slow (-m "not slow")')
    ap.add_argument("--resolve-evolve", action="store_true")
    args = ap.parse_args()
    args.root.mkdir(parents=True, exist_ok=True)
    if args.resolve_evolve:
        print("boxmot[evolve]==25.0.0 + akkf-plugin[tune] resolves to:", resolve_evolve(args.root))
    versions = args.versions or list(dict.fromkeys(bounds()))
    print("| ultralytics | suite | minutes |\n|---|---|---:|")
    ok = True
    for v in versions:
        passed, line, minutes = run_version(args.root, v, args.fast)
        ok &= passed
        print(f"| {v} | {line} | {minutes:.1f} |", flush=True)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
