#!/usr/bin/python3
"""The viewer at scale: 1000 homing agents x 10 000 recorded steps through `dcoupling run`, then
`dcoupling view`, then the page in headless Chromium (offline: the flags below). Prints the run and
view times, the page's size, how long it takes to be ready (navigation start to the first frame
drawn), the time one frame takes to draw, and the frame rate while playing.

Usage: bash bench/priority.sh /usr/bin/python3 bench/viewer.py BUILD/apps/dcoupling [WORK_DIR] [AGENTS] [STEPS]
(priority.sh: as if the shared machine were quiet; the browser inherits the session's priority)
Figures go to docs/performance.md by hand (with the machine and the date).
"""
import json
import math
import os
import subprocess
import sys
import tempfile
import time

from selenium import webdriver
from selenium.webdriver.chrome.service import Service

binary = os.path.abspath(sys.argv[1])
work = sys.argv[2] if len(sys.argv) > 2 else tempfile.mkdtemp(prefix="dcoupling-viewer-bench-")
agents = int(sys.argv[3]) if len(sys.argv) > 3 else 1000
steps = int(sys.argv[4]) if len(sys.argv) > 4 else 10000
os.makedirs(work, exist_ok=True)

# Agents on a ring of starts, each homing to a point on a smaller ring (anchors rotated 20 degrees,
# so the estimates are off); converged_below 0: nobody stops early, every step is recorded.
lines = ["task: homing", "anchors: [[-50, -50], [50, -50], [0, 50]]",
         "anchor_error: {rotation: 20, translation: [2, 1]}", "controller: {gain: -0.4, pairs: all}", "agents:"]
for k in range(agents):
    a = 2 * math.pi * k / agents
    lines.append(f"  - {{start: [{40 * math.cos(a):.4f}, {40 * math.sin(a):.4f}], "
                 f"target: [{10 * math.cos(3 * a):.4f}, {10 * math.sin(3 * a):.4f}]}}")
lines += ["noise: {model: uniform, magnitude: 0.05}", "seed: 1",
          f"simulation: {{integrator: euler, dt: 0.001, duration: {steps / 1000:g}, converged_below: 0}}"]
scenario = os.path.join(work, "bench.yaml")
open(scenario, "w").write("\n".join(lines) + "\n")
out = os.path.join(work, "run")


def timed(*args):
    t0 = time.monotonic()
    subprocess.run([binary, *args], check=True, stdout=subprocess.DEVNULL)
    return time.monotonic() - t0


run_s = timed("run", scenario, "--out", out, "--figures", "none", "-q")
csv_mb = os.path.getsize(os.path.join(out, "trajectory.csv")) / 1e6
view_s = timed("view", out)
page = os.path.join(out, "view.html")
page_mb = os.path.getsize(page) / 1e6

options = webdriver.ChromeOptions()
options.binary_location = "/usr/bin/chromium"
profile = tempfile.mkdtemp(prefix="dcoupling-chromium-")
for flag in ["--headless", "--disable-background-networking", "--disable-component-update", "--no-pings",
             "--host-resolver-rules=MAP * ~NOTFOUND", "--no-first-run", "--force-device-scale-factor=1",
             "--window-size=1400,1000", f"--user-data-dir={profile}"]:
    options.add_argument(flag)
if os.geteuid() == 0:
    options.add_argument("--no-sandbox")
driver = webdriver.Chrome(service=Service("/usr/bin/chromedriver"), options=options)
try:
    opened = []
    for _ in range(3):
        t0 = time.monotonic()
        driver.get("file://" + page)
        while not driver.execute_script("return !!(window.dcouplingView && window.dcouplingView.ready)"):
            time.sleep(0.02)
        opened.append((time.monotonic() - t0, driver.execute_script("return window.dcouplingView.readyAt"),
                       driver.execute_script("return window.dcouplingView.timings")))
    v = "window.dcouplingView."
    frames = driver.execute_script("return " + v + "frames")
    draw_ms = driver.execute_script("return " + v + "benchDraw(100)")
    driver.execute_script(v + "setFrame(0); " + v + "play()")
    c0 = driver.execute_script("return " + v + "drawCount")
    time.sleep(3)
    fps = (driver.execute_script("return " + v + "drawCount") - c0) / 3
    driver.execute_script(v + "pause()")
finally:
    driver.quit()

result = {"agents": agents, "recorded_steps": steps + 1, "run_s": round(run_s, 2), "trajectory_csv_MB": round(csv_mb, 1),
          "view_s": round(view_s, 2), "page_MB": round(page_mb, 1), "frames_kept": frames,
          "open_s (wall, page ready)": [round(w, 2) for w, _, _ in opened],
          "ready_ms since navigation": [round(r) for _, r, _ in opened],
          "page script ms (start, decode, prepare, first draw)": [
              [round(t["scriptStart"]), round(t["decodeMs"]), round(t["prepareMs"]), round(t["firstDrawMs"])]
              for _, _, t in opened],
          "draw_ms per frame": round(draw_ms, 2), "playing_fps": round(fps, 1)}
print(json.dumps(result, indent=2))
