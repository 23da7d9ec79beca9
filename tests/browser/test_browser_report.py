"""The study report (``task=report`` → reports/<study>/report.html) as a browser renders it."""

from __future__ import annotations

import pytest
from selenium.webdriver.common.by import By

from tests.helpers.report_store import TRAIN

#: the rendered text (what a reader sees) of every element matching a CSS selector
TEXTS = "return [...document.querySelectorAll(arguments[0])].map(e => e.innerText.trim())"


@pytest.mark.slow
@pytest.mark.timeout(240)
def test_report_html_renders_tables_and_figures(made_report, chrome, screenshot_dir):
    """The report ``make report`` wrote on the known store (the ``made_report`` fixture)."""
    assert made_report.returncode == 0, made_report.stderr[-3000:]
    reports = made_report.root / "reports"
    page = reports / "demo" / "report.html"
    chrome.get(page.as_uri())
    assert chrome.title == "SenseMap report: demo"
    text = chrome.find_element(By.TAG_NAME, "body").text
    assert "SenseMap benchmark report: study demo" in text

    tables = chrome.find_elements(By.TAG_NAME, "table")
    assert tables and all(t.is_displayed() for t in tables)
    # the rendered text of every cell in one round trip (a WebDriver call per cell was ~1,300 calls)
    cells = chrome.execute_script(TEXTS, "table td")
    # the SenseMapNet/mix SSIM the store holds for the demo study is shown in a table cell
    ssim = TRAIN[("sensemapnet", "mix")][0]
    shown = chrome.execute_script(
        "return [...document.querySelectorAll('table td')].filter(c => c.innerText.trim().startsWith(arguments[0]))",
        f"{ssim:.2f}",
    )
    assert shown and shown[0].is_displayed(), cells[:40]
    headers = " ".join(chrome.execute_script(TEXTS, "table th"))
    assert "SSIM" in headers.upper()

    # every embedded figure decoded (a broken data URI renders with naturalWidth 0)
    images = chrome.find_elements(By.TAG_NAME, "img")
    assert images
    widths = [
        chrome.execute_script("return arguments[0].complete && arguments[0].naturalWidth", i) for i in images
    ]
    assert all(w and w > 0 for w in widths), widths

    chrome.save_screenshot(str(screenshot_dir / "report_top.png"))
    chrome.execute_script("arguments[0].scrollIntoView({block: 'center'})", shown[0])
    chrome.save_screenshot(str(screenshot_dir / "report_ssim_table.png"))
    chrome.execute_script("arguments[0].scrollIntoView()", images[0])
    chrome.save_screenshot(str(screenshot_dir / "report_figure.png"))
