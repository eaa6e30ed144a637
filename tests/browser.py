"""Headless Chromium for the report's browser test (Selenium on Debian's chromium).

``make test`` installs ``chromium`` and ``chromium-driver`` when they are
missing and it runs as root (the Makefile's ``browser`` step); elsewhere the
test that needs them skips, naming what is missing, except on CI (``CI`` set),
where a missing browser fails the test.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import pytest

#: Without the background-networking flags Chromium calls home at start, which
#: the closed network refuses (and the test would count as requests).
CHROMIUM_FLAGS = (
    "--headless=new",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--disable-dev-shm-usage",
    "--force-device-scale-factor=1",
    "--window-size=1280,1600",
)


def _find(*names: str) -> str | None:
    for name in names:
        found = shutil.which(name)
        if found:
            return found
    return None


def browser_or_skip() -> tuple[str, str]:
    """The paths of chromium and chromedriver, or skip (fail on CI) saying which is missing."""
    chromium = _find("chromium", "chromium-browser")
    driver = _find("chromedriver")
    missing = [n for n, p in (("chromium", chromium), ("chromedriver", driver)) if p is None]
    try:
        import selenium  # noqa: F401
    except ImportError:
        missing.append("the selenium package")
    if missing:
        reason = (f"{' and '.join(missing)} not installed (make test installs chromium and "
                  "chromium-driver with apt-get when run as root)")
        if os.environ.get("CI"):
            pytest.fail(f"browser test on CI: {reason}")
        pytest.skip(reason)
    assert chromium is not None and driver is not None
    return chromium, driver


@contextmanager
def chromium_driver() -> Iterator[Any]:
    """A Selenium driver of headless Chromium with a fresh profile, logging the
    console (``browser``) and the network (``performance``)."""
    chromium, driver_path = browser_or_skip()
    os.environ.setdefault("SE_OFFLINE", "true")  # Selenium Manager: download nothing
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    profile = tempfile.mkdtemp(prefix="smarttire-chromium-")
    options = webdriver.ChromeOptions()
    options.binary_location = chromium
    for flag in (*CHROMIUM_FLAGS, f"--user-data-dir={profile}"):
        options.add_argument(flag)
    options.set_capability("goog:loggingPrefs", {"browser": "ALL", "performance": "ALL"})
    driver = webdriver.Chrome(service=Service(driver_path), options=options)
    try:
        driver.set_page_load_timeout(60)
        driver.set_script_timeout(30)
        yield driver
    finally:
        driver.quit()
        shutil.rmtree(profile, ignore_errors=True)


def requests_made(performance_log: list[dict[str, Any]], page: str) -> list[str]:
    """URLs of the requests, from Chromium's ``performance`` log, that the page
    ``page`` made (its own load included) or that left the machine
    (any http, https or ws request, whatever made it)."""
    import json

    urls = []
    for entry in performance_log:
        message = json.loads(entry["message"])["message"]
        if message.get("method") != "Network.requestWillBeSent":
            continue
        params = message["params"]
        url = params["request"]["url"]
        if params.get("documentURL") == page or url.split(":")[0] in ("http", "https", "ws",
                                                                       "wss"):
            urls.append(url)
    return urls


def page_url(path: Path) -> str:
    return path.resolve().as_uri()
