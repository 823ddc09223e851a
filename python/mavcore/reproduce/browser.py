"""Opens a report in a real headless browser (Debian's ``chromium``): the page's own
check reports how many figures loaded (``naturalWidth > 0``) and how many claim rows
were rendered; a screenshot of the page is saved beside it."""

from __future__ import annotations

import re
import shutil
import subprocess
from dataclasses import dataclass
from pathlib import Path

BROWSERS = ("chromium", "chromium-browser", "google-chrome")


def find_browser() -> str | None:
    """The first headless-capable browser on PATH, or None."""
    for name in BROWSERS:
        path = shutil.which(name)
        if path:
            return path
    return None


@dataclass
class BrowserCheck:
    """What the browser rendered."""

    images_total: int
    images_loaded: int
    images_missing: list[str]
    claim_rows: int
    screenshot: Path | None


def _flags(browser: str) -> list[str]:
    # --no-sandbox: the sandbox refuses to run as root (CI containers); the page is ours.
    return [
        browser,
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-dev-shm-usage",
        "--no-first-run",
        "--allow-file-access-from-files",
        "--virtual-time-budget=10000",
    ]


def render(index: Path, screenshot: Path | None = None, timeout: float = 120.0) -> BrowserCheck:
    """Load ``index`` (a file) in headless chromium, read the DOM after the page's load
    check and, with ``screenshot``, save a full-width PNG of the page. Raises
    FileNotFoundError without a browser, RuntimeError when the page did not report."""
    browser = find_browser()
    if browser is None:
        raise FileNotFoundError("no chromium on PATH (Debian package 'chromium')")
    url = index.resolve().as_uri()
    dom = subprocess.run(
        [*_flags(browser), "--dump-dom", url],
        capture_output=True,
        text=True,
        timeout=timeout,
        check=True,
    ).stdout
    body = re.search(r"<body([^>]*)>", dom)
    attrs = dict(re.findall(r'(data-[a-z-]+)="([^"]*)"', body.group(1) if body else ""))
    if "data-images-total" not in attrs:
        raise RuntimeError(f"{index}: the page's load check did not run in {browser}")
    shot = None
    if screenshot is not None:
        subprocess.run(
            [
                *_flags(browser),
                f"--screenshot={screenshot.resolve()}",
                "--window-size=1280,2400",
                url,
            ],
            capture_output=True,
            timeout=timeout,
            check=True,
        )
        shot = screenshot if screenshot.is_file() else None
    return BrowserCheck(
        int(attrs["data-images-total"]),
        int(attrs["data-images-loaded"]),
        attrs.get("data-images-missing", "").split(),
        int(attrs["data-claim-rows-rendered"]),
        shot,
    )
