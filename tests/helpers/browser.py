"""Pages in a real headless browser: Debian's Chromium driven by selenium (scripts/setup.sh
installs chromium and chromium-driver when missing)."""

from __future__ import annotations

import shutil
import time
from contextlib import contextmanager
from pathlib import Path

import numpy as np

CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
DRIVER = shutil.which("chromedriver") or "/usr/bin/chromedriver"


@contextmanager
def chromium(offline: bool = False):
    """A headless Chromium; ``offline``: every host name fails to resolve (no CDN can load)."""
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    assert Path(CHROMIUM).exists() and Path(DRIVER).exists(), (
        "Chromium and its driver are missing: bash scripts/setup.sh installs them (apt: chromium chromium-driver)"
    )
    options = webdriver.ChromeOptions()
    options.binary_location = CHROMIUM
    # software WebGL (SwiftShader): plotly's 3-D scenes need WebGL, and there is no GPU here
    for arg in (
        "--headless=new",
        "--no-sandbox",
        "--disable-dev-shm-usage",
        "--window-size=1200,900",
        "--enable-unsafe-swiftshader",
        "--use-angle=swiftshader",
    ):
        options.add_argument(arg)
    if offline:
        options.add_argument("--host-resolver-rules=MAP * ~NOTFOUND")
    options.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    driver = webdriver.Chrome(options=options, service=Service(DRIVER))
    try:
        yield driver
    finally:
        driver.quit()


def open_page(driver, path: Path, settle_s: float = 1.5) -> list[dict]:
    """Load a local page; returns the console's errors (level SEVERE: script errors, failed loads)."""
    driver.get(path.resolve().as_uri())
    time.sleep(settle_s)  # plotly draws after load
    return [e for e in driver.get_log("browser") if e["level"] == "SEVERE"]


def screenshot(driver, path: Path) -> np.ndarray:
    """Save a screenshot and return it as an (H, W, 3) float array."""
    import matplotlib.image

    driver.save_screenshot(str(path))
    return matplotlib.image.imread(str(path))[..., :3]


def coloured_share(image: np.ndarray) -> float:
    """Share of pixels that are clearly coloured (not white, grey or black): drawn data."""
    spread = image.max(axis=-1) - image.min(axis=-1)
    return float((spread > 0.25).mean())
