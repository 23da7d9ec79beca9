import os
from pathlib import Path

import pytest

from sensemap_bench import sysdeps


@pytest.fixture(scope="module")
def chrome(tmp_path_factory):
    """Debian's headless chromium through Debian's chromedriver (``make deps``), fresh profile.

    Missing packages fail the test with ``make deps``'s one-line instruction (never a skip).
    """
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    missing = sysdeps.problem("chromium", "chromium-driver")
    if missing:
        pytest.fail(missing, pytrace=False)
    options = webdriver.ChromeOptions()
    options.binary_location = sysdeps.binary("chromium")
    for flag in (
        "--headless=new",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        "--no-first-run",
        "--disable-dev-shm-usage",
        f"--user-data-dir={tmp_path_factory.mktemp('chrome-profile')}",
        "--window-size=1600,1000",
    ):
        options.add_argument(flag)
    service = Service(executable_path=sysdeps.binary("chromium-driver"))
    driver = webdriver.Chrome(service=service, options=options)
    driver.set_page_load_timeout(60)
    try:
        yield driver
    finally:
        driver.quit()


@pytest.fixture
def screenshot_dir(tmp_path):
    """Where screenshots go: $SENSEMAP_SCREENSHOT_DIR to keep them (e.g. as CI artifacts), else tmp."""
    path = Path(os.environ.get("SENSEMAP_SCREENSHOT_DIR") or tmp_path / "screenshots")
    path.mkdir(parents=True, exist_ok=True)
    return path
