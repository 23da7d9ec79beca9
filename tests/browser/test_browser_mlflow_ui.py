"""The MLflow UI in a real browser: the experiment's runs and their metrics as a user sees them."""

from __future__ import annotations

import json
import urllib.request

import pytest
from omegaconf import OmegaConf
from PIL import Image
from selenium.webdriver.common.by import By
from selenium.webdriver.common.keys import Keys
from selenium.webdriver.support.ui import WebDriverWait

from sensemap_bench.tracking.run import tracked_run
from sensemap_bench.tracking.server import free_port
from tests.helpers.app import TEST_SEARCHPATH, run_app, start_ui
from tests.helpers.data import make_tiny_dataset

SSIM = {0: 0.61, 1: 0.62, 2: 0.63}
SWEEP = ("train unet+mse demo #0", "train unet+mix demo #1")


def sweep_through_the_app(store) -> None:
    """A real two-job sweep of the app named like a demo training sweep (task name ``train``, model,
    loss, scale); the job is the cheap test task, which logs the dataset folder as its input."""
    dataset = make_tiny_dataset(store.root / "rooms-tiny", n_train=2, n_test=1)
    out = run_app(
        ["-m", "task=sbtest_metrics", "task.name=train", f"+task.dataset={dataset}", "model=unet",
         "loss=mse,mix", "scale=demo", "tracking.experiment=sensemap-bench", TEST_SEARCHPATH],
        store.env,
        store.root,
        timeout=400,
    )
    assert out.returncode == 0, out.stderr[-3000:]


def finished_runs(store) -> dict[int, str]:
    """Three finished runs logged through the harness's own tracked_run (loss curve + final ssim)."""
    ids = {}
    for seed, ssim in SSIM.items():
        cfg = OmegaConf.create(
            {
                "task": {"name": f"uitest-{seed}"},
                "seed": seed,
                "tracking": {
                    "uri": store.uri,
                    "experiment": "sensemap-bench",
                    "artifact_root": str(store.root / "mlartifacts"),
                },
            }
        )
        with tracked_run(cfg) as run:
            for step in range(5):
                run.log_metrics({"loss": 1.0 / (step + 1)}, step=step)
            run.log_metrics({"ssim": ssim})
            ids[seed] = run.run_id
    return ids


def page_text(driver) -> str:
    return driver.find_element(By.TAG_NAME, "body").text


def wait_text(driver, predicate, what: str, timeout: float = 90) -> str:
    WebDriverWait(driver, timeout, poll_frequency=0.25).until(
        lambda d: predicate(page_text(d)), message=f"UI never showed {what}"
    )
    return page_text(driver)


def save(driver, path):
    driver.save_screenshot(str(path))
    with Image.open(path) as image:  # a real, non-blank capture
        assert image.size[0] >= 1200 and len(image.convert("L").getcolors(256)) > 20
    return path


def rest(base: str, path: str, body: dict | None = None) -> dict:
    data = json.dumps(body).encode() if body is not None else None
    req = urllib.request.Request(
        f"{base}/api/2.0/mlflow/{path}",
        data=data,
        method="POST" if data else "GET",
        headers={"Content-Type": "application/json"},
    )
    with urllib.request.urlopen(req, timeout=30) as resp:
        assert resp.status == 200
        return json.load(resp)


def click(driver, element) -> None:
    driver.execute_script("arguments[0].scrollIntoView({block: 'center'})", element)
    element.click()


@pytest.mark.slow
@pytest.mark.timeout(900)
def test_make_ui_serves_runs_and_metrics_to_a_browser(store, chrome, screenshot_dir):
    """``make ui`` itself (free loopback port) over a store with finished runs: page, REST API, browser."""
    sweep_through_the_app(store)
    ids = finished_runs(store)
    with start_ui(store, free_port(), store.root / "ui.log") as base:
        with urllib.request.urlopen(f"{base}/", timeout=30) as resp:
            assert resp.status == 200 and "<html" in resp.read().decode().lower()
        (experiment,) = [
            e
            for e in rest(base, "experiments/search?max_results=10")["experiments"]
            if e["name"] == "sensemap-bench"
        ]
        experiment_id = experiment["experiment_id"]
        found = rest(base, "runs/search", {"experiment_ids": [experiment_id]})["runs"]
        assert set(ids.values()) <= {r["info"]["run_id"] for r in found} and len(found) == 3 + 3

        # as a user opens it: the home page, "Model training" (MLflow 3's UI starts in GenAI mode),
        # the experiment's name; a model-development experiment opens on its runs table
        chrome.get(f"{base}/")
        wait_text(chrome, lambda t: "Model training" in t and "sensemap-bench" in t, "the home page")
        click(chrome, chrome.find_element(By.XPATH, "//*[normalize-space(text())='Model training']"))
        click(chrome, chrome.find_element(By.LINK_TEXT, "sensemap-bench"))
        text = wait_text(chrome, lambda t: "6 matching runs" in t and "sweep train demo" in t, "runs table")
        assert "/runs" in chrome.current_url and "Send your first trace" not in text
        headers = {h.text for h in chrome.find_elements(By.CSS_SELECTOR, "[role=columnheader]")}
        assert {"Run Name", "Created", "Dataset", "Duration", "Source"} <= headers, headers
        assert all(f"uitest-{s}" in text for s in SSIM)
        # the sweep's parent row expands to its children: named by what they are, with their dataset
        # (Dataset column) and where they came from (Source column)
        parent = chrome.find_element(By.XPATH, "//*[@role='row'][.//*[contains(text(), 'sweep train demo')]]")
        expander = "button[data-component-id*='runnamecellrenderer']"
        click(chrome, parent.find_element(By.CSS_SELECTOR, expander))
        text = wait_text(chrome, lambda t: all(n in t for n in SWEEP), "the sweep's children")
        for name in SWEEP:
            pinned = chrome.find_element(
                By.XPATH, f"//*[@role='row'][.//*[normalize-space(text())='{name}']]"
            )
            # the grid draws a row as a pinned part (name) and a scrolling part (the other columns)
            row_id = pinned.get_attribute("row-id")
            parts = chrome.find_elements(By.CSS_SELECTOR, f"[role=row][row-id='{row_id}']")
            row = " ".join(p.text for p in parts)
            assert "rooms-tiny" in row and "python -m sensemap_bench" in row, row
        save(chrome, screenshot_dir / "mlflow_runs.png")

        chrome.get(f"{base}/#/experiments/{experiment_id}/runs")
        wait_text(chrome, lambda t: "6 matching runs" in t, "the runs table again")
        # the UI filters on the logged metric: ssim > 0.615 keeps exactly the two better runs
        box = chrome.find_element(By.CSS_SELECTOR, "input[placeholder*='metrics.']")
        box.send_keys("metrics.ssim > 0.615", Keys.ENTER)
        text = wait_text(chrome, lambda t: "2 matching runs" in t and "uitest-0" not in t, "the ssim filter")
        assert "uitest-1" in text and "uitest-2" in text
        save(chrome, screenshot_dir / "mlflow_runs_ssim_filter.png")

        # a run's page lists its metrics with their values
        chrome.get(f"{base}/#/experiments/{experiment_id}/runs/{ids[0]}")
        text = wait_text(chrome, lambda t: "Metrics (2)" in t and "ssim" in t, "the run's metrics")
        metrics = text.split("Metrics (2)")[1].split("Parameters")[0].split()
        assert metrics[metrics.index("ssim") + 1] == "0.61" and metrics[metrics.index("loss") + 1] == "0.2"
        assert "Finished" in text
        cell = chrome.find_element(By.XPATH, "//*[normalize-space(text())='ssim']")
        chrome.execute_script("arguments[0].scrollIntoView({block: 'center'})", cell)
        save(chrome, screenshot_dir / "mlflow_run_metrics.png")
