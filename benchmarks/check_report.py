"""Render an ``akkf eval --report`` page in a real headless browser and check that every image loaded.

    python benchmarks/check_report.py REPORT_DIR [--screenshot shot.png]
    python benchmarks/check_report.py REPORT_DIR --eval DATA_DIR [akkf eval options...]  # run akkf eval first

The page sets ``<body data-images-loaded="ok/total">`` on its load event (``naturalWidth > 0`` per image); Chromium's
``--dump-dom`` gives the DOM after it, ``--screenshot`` a picture to look at. Chromium: ``apt-get install chromium``
(Debian). Exit status 0 when all images loaded, 1 when some did not, 2 without a browser.
"""

from __future__ import annotations

import argparse
import re
import shutil
import subprocess
import sys
from pathlib import Path

BROWSERS = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")
FLAGS = ("--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars", "--virtual-time-budget=10000",
         "--no-first-run", "--no-default-browser-check")


def find_browser() -> str | None:
    """Path of a Chromium-family browser on PATH, or None."""
    return next((p for p in map(shutil.which, BROWSERS) if p), None)


def render(html: Path, screenshot: Path | None = None, browser: str | None = None, width: int = 1280,
           height: int = 3000, timeout: float = 120) -> dict:
    """Open ``html`` headless: ``{"loaded": ok, "total": n, "dom": text, "screenshot": path or None}``.

    ``loaded``/``total`` are None when the page never set ``data-images-loaded`` (its script did not run).

    Raises:
        FileNotFoundError: No browser found.
    """
    browser = browser or find_browser()
    if browser is None:
        raise FileNotFoundError(f"no headless browser found (tried {', '.join(BROWSERS)}): apt-get install chromium")
    uri = Path(html).resolve().as_uri()
    dom = subprocess.run([browser, *FLAGS, "--dump-dom", uri], capture_output=True, text=True, timeout=timeout).stdout
    m = re.search(r'data-images-loaded="(\d+)/(\d+)"', dom)
    shot = None
    if screenshot is not None:
        screenshot = Path(screenshot).resolve()
        subprocess.run([browser, *FLAGS, f"--window-size={width},{height}", f"--screenshot={screenshot}", uri],
                       capture_output=True, text=True, timeout=timeout)
        shot = screenshot if screenshot.is_file() else None
    return {"loaded": int(m.group(1)) if m else None, "total": int(m.group(2)) if m else None, "dom": dom,
            "screenshot": shot}


def main(argv: list[str] | None = None) -> int:
    """Optionally run ``akkf eval --report``, then render the report and print what loaded."""
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("report_dir", type=Path)
    p.add_argument("--screenshot", type=Path, default=None, help="default: REPORT_DIR/screenshot.png")
    p.add_argument("--eval", type=Path, default=None, metavar="DATA_DIR",
                   help="run akkf eval DATA_DIR --report REPORT_DIR first (further options go to akkf eval)")
    args, rest = p.parse_known_args(argv)
    if args.eval is not None:
        cmd = [sys.executable, "-m", "akkf_plugin.cli", "eval", str(args.eval), "--report", str(args.report_dir),
               *rest]
        print("$", " ".join(cmd[2:]), flush=True)
        if subprocess.run(cmd).returncode != 0:
            return 1
    html = args.report_dir / "report.html"
    if find_browser() is None:
        print("no headless browser (apt-get install chromium): not checked")
        return 2
    out = render(html, args.screenshot or args.report_dir / "screenshot.png")
    print(f"{html}: {out['loaded']}/{out['total']} images loaded; screenshot {out['screenshot']}")
    return 0 if out["total"] and out["loaded"] == out["total"] else 1


if __name__ == "__main__":
    sys.exit(main())
