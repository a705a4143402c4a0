"""Screenshots of the teaching page in headless Chromium, and the view's frame rate reached.

    .venv/bin/python benchmarks/page/page_screenshots.py [--policy RUN_FOLDER] [--out benchmarks]

Starts `olaf serve` (Can, the embedded critic's read-back, the 480x480 people's view) on a
pretrained policy, drives it as a person would (start, stop with the space bar, type a
correction, send it), and saves three screenshots: the running robot (serve_view.png), the
read-back of the correction before it is used (serve_readback.png) and, after "Use it" and the
saved episode, the lists of corrections and episodes (serve_lists.png). Prints the view's frame
rate as the page reports it.
"""

from __future__ import annotations

import argparse
import shutil
import tempfile
import threading
import time
from pathlib import Path

from olaf.serve import ServeConfig, serve


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--policy", default="runs/exp/table1_can_fast/can/seed0/pretrain/policy")
    parser.add_argument("--out", default="benchmarks")
    parser.add_argument("--correction", default="Move to your left to get above the can.")
    args = parser.parse_args()
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service
    from selenium.webdriver.common.action_chains import ActionChains
    from selenium.webdriver.common.by import By
    from selenium.webdriver.support.ui import WebDriverWait

    tmp = Path(tempfile.mkdtemp())
    ready = threading.Event()
    config = ServeConfig(task="can", policy=args.policy, out=str(tmp / "people.hdf5"), port=0, max_stops=1)
    thread = threading.Thread(target=serve, args=(config, ready), daemon=True)
    thread.start()
    assert ready.wait(120), "server did not start"
    server = ready.server  # type: ignore[attr-defined]
    base = f"http://127.0.0.1:{server.server_address[1]}"
    options = webdriver.ChromeOptions()
    options.binary_location = shutil.which("chromium")
    for flag in ("--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
                 "--disable-component-update", "--disable-sync", "--no-first-run", "--window-size=1280,1300",
                 f"--user-data-dir={tmp / 'chrome'}"):
        options.add_argument(flag)
    browser = webdriver.Chrome(service=Service(shutil.which("chromedriver")), options=options)
    out = Path(args.out)
    try:
        wait = WebDriverWait(browser, 120, poll_frequency=0.1)
        status = lambda: browser.find_element(By.ID, "status").text  # noqa: E731
        browser.get(base + "/")
        wait.until(lambda b: status() == "waiting")
        browser.find_element(By.ID, "start").click()
        wait.until(lambda b: status() == "running" and int(browser.find_element(By.ID, "step").text) >= 40)
        time.sleep(2.0)
        fps = browser.find_element(By.ID, "fps").text
        browser.save_screenshot(str(out / "serve_view.png"))
        ActionChains(browser).send_keys(" ").perform()
        wait.until(lambda b: status() == "stopped")
        browser.find_element(By.ID, "correction").send_keys(args.correction)
        browser.find_element(By.ID, "send").click()
        wait.until(lambda b: status() == "confirm")
        intent = browser.find_element(By.ID, "rb_intent").text
        move = browser.find_element(By.ID, "rb_move").text
        browser.save_screenshot(str(out / "serve_readback.png"))
        browser.find_element(By.ID, "confirm").click()
        wait.until(lambda b: int(browser.find_element(By.ID, "saved").text) == 1)
        time.sleep(0.5)
        browser.execute_script("document.getElementById('corrections').scrollIntoView()")
        browser.save_screenshot(str(out / "serve_lists.png"))
    finally:
        browser.quit()
        server.shutdown()
        thread.join(30)
    print(f"view frame rate on the page while the robot ran: {fps} fps (two 480x480 cameras)")
    print(f"read-back of {args.correction!r}: {intent} / {move}")
    print(f"screenshots: {out / 'serve_view.png'}, {out / 'serve_readback.png'}, {out / 'serve_lists.png'}")


if __name__ == "__main__":
    main()
