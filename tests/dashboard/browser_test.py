"""The dashboard in a real headless browser (Debian's chromium via chromedriver,
python3-selenium), against a live distributed run that browser_test.sh started.

  browser_test.py --url URL --run NAME --run-dir DIR --kill-pid PID --marker FILE
                  --nobody-url URL2 --out DIR

Asserts, each with a bounded wait: the run's curve gains points while the run
goes; the latest evaluation shown equals eval.csv's row of the same
global_episode, column by column by name; all processes appear alive; after
SIGKILL of PID (an actor; FILE is then created so that the shell starts its
replacement) the page shows that actor lost (lease expired) and restarted;
the finished run shows "completed", the success table equal to summary.json
and the switch figure; a run id nobody publishes shows "no data yet".
Screenshots: OUT/dashboard-running.png and OUT/dashboard-finished.png.
"""

import argparse
import csv
import json
import math
import os
import signal
import sys
import tempfile
import time

from selenium import webdriver
from selenium.webdriver.chrome.options import Options
from selenium.webdriver.chrome.service import Service
from selenium.webdriver.common.by import By


def log(*args):
    print("[browser]", *args, flush=True)


def wait_until(what, fn, timeout):
    """fn() until it returns a true value (which is returned); fails after timeout s."""
    t0 = time.monotonic()
    last_error = None
    while time.monotonic() - t0 < timeout:
        try:
            value = fn()
            if value:
                return value
        except Exception as e:  # an element replaced while being read: try again
            last_error = e
        time.sleep(0.2)
    raise AssertionError(f"timed out after {timeout} s waiting for {what} (last error: {last_error})")


def close(a, b):
    return math.isclose(a, b, rel_tol=1e-9, abs_tol=1e-12)


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--url", required=True)
    p.add_argument("--run", required=True)
    p.add_argument("--run-dir", required=True)
    p.add_argument("--kill-pid", type=int, required=True)
    p.add_argument("--marker", required=True)
    p.add_argument("--nobody-url", required=True)
    p.add_argument("--out", required=True)
    p.add_argument("--chromium", default="/usr/bin/chromium")
    p.add_argument("--chromedriver", default="/usr/bin/chromedriver")
    a = p.parse_args()

    opts = Options()
    opts.binary_location = a.chromium
    for flag in ["--headless=new", "--no-sandbox", "--disable-gpu", "--window-size=1400,1900",
                 "--disable-dev-shm-usage", "--no-first-run", "--disable-extensions",
                 f"--user-data-dir={tempfile.mkdtemp(prefix='dashboard-chromium-')}"]:
        opts.add_argument(flag)
    driver = webdriver.Chrome(service=Service(a.chromedriver), options=opts)
    driver.set_page_load_timeout(30)
    try:
        run_checks(driver, a)
    finally:
        driver.quit()


def run_checks(driver, a):
    t0 = time.monotonic()
    driver.get(a.url)
    sel = f'section.run[data-run="{a.run}"]'
    section = lambda: driver.find_element(By.CSS_SELECTOR, sel)
    state = lambda: section().find_element(By.CSS_SELECTOR, ".status").get_attribute("data-state")
    points = lambda: int(section().get_attribute("data-points"))
    wait_until("the run's panel", section, 20)
    log(f"page loaded in {time.monotonic() - t0:.1f} s")

    # The curve gains points while the run goes.
    n1 = wait_until("a first evaluation on the page", lambda: points() >= 1 and points(), 60)
    s1 = state()
    assert s1 == "running", f"status {s1!r} at {n1} points, expected running"
    n2 = wait_until("more points", lambda: points() > n1 and points(), 40)
    s2 = state()
    assert s2 == "running", f"the run is {s2!r} when the curve grew"
    log(f"curve: {n1} -> {n2} points while the run is {s2}")

    # The numbers shown are eval.csv's, by column name.
    compare_latest(driver, sel, a.run_dir)

    # Every process on DDS, then SIGKILL one actor: lost (lease expired), restarted.
    def alive(role):
        rows = section().find_elements(By.CSS_SELECTOR, f'table.peers tr[data-role="{role}"]')
        return rows and int(rows[0].get_attribute("data-alive")) >= 1
    for role in ["learner", "evaluator", "actor 0", "actor 1"]:
        wait_until(f"{role} alive on the page", lambda: alive(role), 30)
    driver.save_screenshot(os.path.join(a.out, "dashboard-running.png"))
    os.kill(a.kill_pid, signal.SIGKILL)
    killed = time.monotonic()
    open(a.marker, "w").close()
    log("actor 1 SIGKILLed")

    def peer(role, key):
        rows = section().find_elements(By.CSS_SELECTOR, f'table.peers tr[data-role="{role}"]')
        return int(rows[0].get_attribute(key)) if rows else 0
    wait_until("actor 1 lost on the page",
               lambda: section().find_elements(
                   By.CSS_SELECTOR, 'ul.events li[data-kind="lost"][data-role="actor 1"]')
               and peer("actor 1", "data-lost") >= 1, 40)
    log(f"actor 1 shown lost {time.monotonic() - killed:.1f} s after the kill")
    wait_until("actor 1 restarted on the page", lambda: peer("actor 1", "data-restarts") >= 1, 30)
    log(f"actor 1 shown restarted (restarts {peer('actor 1', 'data-restarts')})")
    section().find_element(By.CSS_SELECTOR, "table.peers").location_once_scrolled_into_view
    driver.save_screenshot(os.path.join(a.out, "dashboard-fault.png"))

    # The finished run: its status, the success table of summary.json, the switch figure.
    wait_until("status completed", lambda: state() == "completed", 90)
    summary = json.load(open(os.path.join(a.run_dir, "summary.json")))
    read_table = """return [...document.querySelectorAll(arguments[0] + ' table.success tr[data-bound]')].map(
        (r) => [Number(r.getAttribute('data-bound')), Object.fromEntries([...r.querySelectorAll('td[data-col]')].map(
          (c) => [c.getAttribute('data-col'), Number(c.getAttribute('data-value'))]))]);"""
    table = wait_until("the success table", lambda: (
        lambda t: len(t) == len(summary["stages"]) and t)(driver.execute_script(read_table, sel)), 20)
    for (bound, cells), stage in zip(table, summary["stages"]):
        assert close(bound, stage["bound"]), f"bound {bound} vs {stage['bound']}"
        assert len(cells) >= 5, cells
        for name, value in cells.items():
            assert close(value, stage[name]), f"success table F={bound} {name}: {value} vs {stage[name]}"
    log("success table = summary.json: " + ", ".join(
        f"F={s['bound']} verified {s['verified_success']}" for s in summary["stages"]))
    wait_until("the switch figure", lambda: driver.execute_script(
        f"const i = document.querySelector('{sel} img.switch'); return i && i.complete && i.naturalWidth"), 20)
    compare_latest(driver, sel, a.run_dir)
    driver.execute_script("window.scrollTo(0, 0)")
    driver.save_screenshot(os.path.join(a.out, "dashboard-finished.png"))

    # A run id nobody publishes: "no data yet", at once.
    t = time.monotonic()
    driver.get(a.nobody_url)
    wait_until("'no data yet'", lambda: any(
        e.is_displayed() and e.text == "no data yet"
        for e in driver.find_elements(By.CSS_SELECTOR, "section.run .nodata")), 15)
    st = driver.find_element(By.CSS_SELECTOR, "section.run .status").get_attribute("data-state")
    assert st == "no data yet", st
    log(f"a run id nobody publishes: 'no data yet' after {time.monotonic() - t:.1f} s")


READ_LATEST = """
const t = document.querySelector(arguments[0] + ' table.latest');
if (!t || !t.getAttribute('data-global-episode')) return null;
return {episode: Number(t.getAttribute('data-global-episode')),
        rows: [...t.querySelectorAll('tr[data-col]')].map(
          (r) => [r.getAttribute('data-col'), r.getAttribute('data-value'), r.querySelector('td').textContent])};
"""


def compare_latest(driver, sel, run_dir):
    """The latest evaluation the page shows equals eval.csv's row, column by column."""
    # Read in one script: the table is redrawn as points arrive.
    latest = wait_until("the latest evaluation", lambda: driver.execute_script(READ_LATEST, sel), 20)
    episode = latest["episode"]
    shown = {name: (value, text) for name, value, text in latest["rows"]}
    rows = [r for r in csv.DictReader(open(os.path.join(run_dir, "eval.csv")))
            if int(r["global_episode"]) == episode]
    assert rows, f"eval.csv has no global_episode {episode}"
    want = rows[-1]
    assert len(shown) >= 12, shown
    for name, (value, text) in shown.items():
        assert name in want, f"the page shows {name}, eval.csv has no such column"
        assert close(float(value), float(want[name])), f"{name}: page {value}, eval.csv {want[name]}"
        # The text is the value to 6 significant digits.
        assert math.isclose(float(text), float(want[name]), rel_tol=1e-5, abs_tol=1e-9), \
            f"{name}: shown {text}, eval.csv {want[name]}"
    log(f"latest evaluation (global episode {episode}) = eval.csv ({len(shown)} columns): " +
        ", ".join(f"{k}={shown[k][1]}" for k in ["bound", "success", "verified_success", "mean_return"]))


if __name__ == "__main__":
    try:
        main()
    except AssertionError as e:
        print(f"FAIL: {e}", file=sys.stderr)
        sys.exit(1)
