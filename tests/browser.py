"""The Chromium the report's browser tests drive: found (and on Debian as root, installed) by
``make browser``, a visible set-up step that ``make test`` runs first.

Where a browser is looked for, in order:

1. ``ROBCONF_CHROMIUM``: a path to a Chromium or Chrome executable (anything Playwright can launch);
2. the system's: ``/usr/bin/chromium`` (Debian, Ubuntu's deb), ``/usr/bin/chromium-browser``,
   ``/snap/bin/chromium`` (snap), ``google-chrome``, ``chromium`` on ``PATH``;
3. one Playwright downloaded (``.venv/bin/python -m playwright install chromium``, in
   ``PLAYWRIGHT_BROWSERS_PATH`` or ``~/.cache/ms-playwright``).

``python tests/browser.py`` prints the browser found. When there is none it prints what to
install; with ``--install``, run as root where ``apt-get`` exists, it installs Debian's
``chromium`` itself and says so first (the only step of the test set-up that changes the
system). Without a browser the browser tests skip with one line naming ``make browser``; the
rest of the suite runs.
"""

from __future__ import annotations

import glob
import os
import shutil
import subprocess
import sys
from pathlib import Path

SYSTEM = ["/usr/bin/chromium", "/usr/bin/chromium-browser", "/snap/bin/chromium"]
ON_PATH = ["chromium", "chromium-browser", "google-chrome", "google-chrome-stable"]
#: the reason the browser tests give when they skip
SKIP_REASON = ("no Chromium for the report's browser tests: run `make browser` (it says what to install), "
               "or set ROBCONF_CHROMIUM=/path/to/chromium")
HOW_TO_INSTALL = """\
make browser: no Chromium found for the report's browser tests. Install one of:
  sudo apt-get install chromium                  (Debian, Ubuntu)
  sudo snap install chromium                     (snap)
  .venv/bin/python -m playwright install chromium  (Playwright's own build; needs a download)
or point ROBCONF_CHROMIUM at a Chromium or Chrome executable. Without one the browser tests
skip and the rest of the suite runs."""


def _playwright_builds() -> list[str]:
    roots = [os.environ.get("PLAYWRIGHT_BROWSERS_PATH", ""), str(Path.home() / ".cache" / "ms-playwright")]
    found: list[str] = []
    for root in filter(None, roots):
        for pattern in ("chromium-*/chrome-linux*/chrome", "chromium_headless_shell-*/chrome-linux*/headless_shell",
                        "chromium-*/chrome-mac*/Chromium.app/Contents/MacOS/Chromium"):
            found.extend(sorted(glob.glob(os.path.join(root, pattern)), reverse=True))
    return found


def find_chromium() -> Path | None:
    """The Chromium to use, or None (see the module's docstring for the order)."""
    given = os.environ.get("ROBCONF_CHROMIUM")
    if given:
        return Path(given) if os.access(given, os.X_OK) else None  # a wrong path is not silently replaced
    candidates = [*SYSTEM, *filter(None, map(shutil.which, ON_PATH)), *_playwright_builds()]
    for path in candidates:
        if os.path.isfile(path) and os.access(path, os.X_OK):
            return Path(path)
    return None


def install_with_apt() -> bool:
    """Install Debian's chromium with apt-get when root and apt exists (loudly); whether it ran."""
    if not hasattr(os, "geteuid") or os.geteuid() != 0 or shutil.which("apt-get") is None:
        return False
    print("make browser: no Chromium found; running as root with apt-get, so installing Debian's chromium:\n"
          "  apt-get update && apt-get install -y chromium", flush=True)
    env = dict(os.environ, DEBIAN_FRONTEND="noninteractive")
    subprocess.run(["apt-get", "update", "-q"], check=True, env=env, timeout=900)
    subprocess.run(["apt-get", "install", "-y", "-q", "chromium"], check=True, env=env, timeout=1800)
    return True


def main(argv: list[str]) -> int:
    found = find_chromium()
    if found is None and os.environ.get("ROBCONF_CHROMIUM"):
        print(f"make browser: ROBCONF_CHROMIUM={os.environ['ROBCONF_CHROMIUM']} is not an executable file")
        return 2
    if found is None and "--install" in argv and install_with_apt():
        found = find_chromium()
    if found is None:
        print(HOW_TO_INSTALL)
        return 0  # not an error: the browser tests skip, naming this step
    print(f"make browser: the report's browser tests use {found}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
