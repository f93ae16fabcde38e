"""The viewer in a real browser: headless Chromium (Debian's chromium + chromium-driver, driven by
python3-selenium), nothing allowed off the machine.

For a homing, a formation (unicycles), a 3-D and two sweep folders written by the real binary,
each page `dcoupling view` writes must load with no console error and no network request, draw
every agent's marker where its position (read here from trajectory.csv) maps to, through the
page's own world-to-pixel map and in the screenshot's pixels, and move when the slider does.
Screenshots are kept under WORK/screenshots.

Usage: /usr/bin/python3 test_viewer.py DCOUPLING_BINARY SOURCE_DIR WORK_DIR
Exit 77 (skipped) when chromium, chromedriver or selenium are missing.
"""
import csv
import io
import json
import math
import os
import shutil
import subprocess
import sys
import tempfile
import unittest

BINARY, SOURCE, WORK = sys.argv[1:4] if len(sys.argv) >= 4 else (None, None, None)
CHROMIUM, CHROMEDRIVER = "/usr/bin/chromium", "/usr/bin/chromedriver"

try:
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service
    from selenium.webdriver.common.action_chains import ActionChains
    from selenium.webdriver.common.by import By
    from selenium.webdriver.common.keys import Keys
    from PIL import Image
except ImportError as e:  # pragma: no cover
    print(f"skipped: {e} (Debian: python3-selenium python3-pil)")
    sys.exit(77)
if not (os.access(CHROMIUM, os.X_OK) and os.access(CHROMEDRIVER, os.X_OK)):
    print("skipped: chromium or chromedriver is not installed (Debian: chromium chromium-driver)")
    sys.exit(77)


def dcoupling(*args):
    done = subprocess.run([BINARY, *args], cwd=SOURCE, capture_output=True, text=True, timeout=120)
    if done.returncode != 0:
        raise AssertionError(f"dcoupling {' '.join(args)} exited {done.returncode}: {done.stderr}")
    return done.stdout


def read_csv(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def close(a, b, tol):
    return abs(a - b) <= tol


class ViewerInBrowser(unittest.TestCase):
    driver = None
    extent = {}  # the largest |coordinate| of each folder's trajectory.csv

    @classmethod
    def setUpClass(cls):
        shutil.rmtree(WORK, ignore_errors=True)
        os.makedirs(os.path.join(WORK, "screenshots"))
        cls.folders = {}

        def run(name, *args):
            out = os.path.join(WORK, name)
            dcoupling(*args, "--out", out, "--figures", "none")
            cls.folders[name] = out

        run("homing", "run", "examples/homing_waypoints.yaml")
        run("formation", "run", "examples/formation_unicycle.yaml")
        run("homing3d", "run", "examples/homing_3d.yaml")
        run("sweep_curve", "sweep", "examples/homing.yaml", "--rotations", "-180:180:30", "--trials", "2")
        run("sweep_map", "sweep", "examples/formation.yaml", "--rotations", "0:180:45", "--perturbations",
            "0:20:5", "--trials", "2")
        for out in cls.folders.values():
            dcoupling("view", out)

        options = webdriver.ChromeOptions()
        options.binary_location = CHROMIUM
        cls.profile = tempfile.mkdtemp(prefix="dcoupling-chromium-")
        for flag in ["--headless", "--disable-background-networking", "--disable-component-update",
                     "--no-pings", "--host-resolver-rules=MAP * ~NOTFOUND", "--no-first-run",
                     "--disable-default-apps", "--disable-sync", "--disable-extensions",
                     "--force-device-scale-factor=1", "--window-size=1200,900",
                     f"--user-data-dir={cls.profile}"]:
            options.add_argument(flag)
        if os.geteuid() == 0:
            options.add_argument("--no-sandbox")
        options.set_capability("goog:loggingPrefs", {"browser": "ALL", "performance": "ALL"})
        cls.driver = webdriver.Chrome(service=Service(CHROMEDRIVER), options=options)
        cls.driver.set_window_size(1200, 900)

    @classmethod
    def tearDownClass(cls):
        if cls.driver:
            cls.driver.quit()
        shutil.rmtree(cls.profile, ignore_errors=True)

    # ---- helpers ---------------------------------------------------------------------
    def open_page(self, name):
        d = self.driver
        d.get_log("browser"), d.get_log("performance")  # drop what came before
        url = "file://" + os.path.join(self.folders[name], "view.html")
        d.get(url)
        for _ in range(100):
            if d.execute_script("return !!(window.dcouplingView && window.dcouplingView.ready)"):
                break
            d.implicitly_wait(0.05)
        self.assertTrue(d.execute_script("return window.dcouplingView.ready"), f"{name}: page never ready")
        self.check_quiet(name, url)
        return url

    def check_quiet(self, name, url):
        """No console error and no request other than the page itself."""
        d = self.driver
        errors = [e for e in d.get_log("browser") if e.get("level") in ("SEVERE", "WARNING")]
        self.assertEqual(errors, [], f"{name}: console messages")
        resources = d.execute_script("return performance.getEntriesByType('resource').map(e => e.name)")
        self.assertEqual(resources, [], f"{name}: resources fetched")
        requested = []
        for entry in d.get_log("performance"):
            message = json.loads(entry["message"])["message"]
            if message.get("method") == "Network.requestWillBeSent":
                requested.append(message["params"]["request"]["url"])
        self.assertTrue(all(u == url for u in requested), f"{name}: requests {requested}")

    def screenshot(self, name):
        png = self.driver.get_screenshot_as_png()
        with open(os.path.join(WORK, "screenshots", name + ".png"), "wb") as f:
            f.write(png)
        return Image.open(io.BytesIO(png)).convert("RGB")

    def view(self, script, *args):
        return self.driver.execute_script("return window.dcouplingView." + script, *args)

    def assert_colour_at(self, image, xy, rgb, what, tol=40):
        x, y = int(round(xy[0])), int(round(xy[1]))
        got = image.getpixel((x, y))
        self.assertTrue(all(abs(g - w) <= tol for g, w in zip(got, rgb)),
                        f"{what}: pixel ({x}, {y}) is {got}, expected the marker colour {rgb}")

    def csv_positions(self, name, t):
        """Each agent's position at time t, from trajectory.csv (the oracle): its last row at or
        before t (a homing agent that stopped early has no later rows and stays where it stopped)."""
        rows = read_csv(os.path.join(self.folders[name], "trajectory.csv"))
        self.extent[name] = max(abs(float(r[c])) for r in rows for c in ("x", "y", "z") if c in r)
        out, when = {}, {}
        for r in rows:
            k, tr = int(r["agent"]), float(r["t"])
            if tr <= t + 1e-9 and tr >= when.get(k, -math.inf):
                out[k], when[k] = [float(r[c]) for c in ("x", "y", "z") if c in r], tr
        return out

    def check_markers(self, name, image, frame):
        """Every agent (whose marker no other covers) is drawn where its CSV position maps to."""
        t = self.view("time(arguments[0])", frame)
        truth = self.csv_positions(name, t)
        agents = self.view("agents")
        self.assertEqual(sorted(truth), list(range(agents)), f"{name}: agents at t = {t}")
        # One round trip: the page's values and its map of the CSV positions.
        page = self.driver.execute_script("""
            const v = window.dcouplingView, f = arguments[0], truth = arguments[1], out = {panes: []};
            out.radius = v.markerRadius;
            out.positions = truth.map((p, k) => v.position(k, f));
            out.colours = truth.map((p, k) => v.agentColour(k));
            for (let q = 0; q < v.panes; ++q) {
              const [a, b] = v.paneAxes(q);
              out.panes.push(truth.map((p) => v.worldToPixel(q, p[a], p[b])));
            }
            return out;""", frame, [truth[k] for k in range(agents)])
        radius = page["radius"]
        for k in range(agents):
            for i, (got, want) in enumerate(zip(page["positions"][k], truth[k])):
                # 16-bit codes on the agent's own range: within 1/131068 of its travel.
                self.assertTrue(close(got, want, 2e-5 * max(1.0, self.extent[name])),
                                f"{name}: agent {k} coordinate {i} at t = {t}: page {got}, CSV {want}")
        checked = 0
        for pane, pixels in enumerate(page["panes"]):
            for k, px in enumerate(pixels):
                if any(math.dist(px, pixels[j]) < 2.5 * radius for j in range(agents) if j != k):
                    continue  # covered by another marker
                self.assert_colour_at(image, px, page["colours"][k], f"{name}: agent {k} pane {pane} t = {t}")
                checked += 1
        self.assertGreater(checked, 0, f"{name}: no marker could be checked")
        return {k: page["panes"][0][k] for k in range(agents)}

    def check_run(self, name, expect_panes):
        self.open_page(name)
        frames = self.view("frames")
        self.assertGreater(frames, 10)
        self.assertEqual(self.view("panes"), expect_panes)
        # The map is affine with one scale and y up.
        p0 = self.view("worldToPixel(0, 0, 0)")
        p1 = self.view("worldToPixel(0, 1, 1)")
        self.assertAlmostEqual(p1[0] - p0[0], p0[1] - p1[1], places=6)
        self.assertGreater(p1[0] - p0[0], 0)
        # Frame 0, then the slider moved by the keyboard to the end: the frame and the markers follow.
        self.assertEqual(self.view("frame"), 0)
        start = self.check_markers(name, self.screenshot(name + "-start"), 0)
        slider = self.driver.find_element(By.ID, "dcv-slider")
        slider.send_keys(Keys.END)
        self.assertEqual(self.view("frame"), frames - 1)
        self.assertEqual(int(slider.get_attribute("value")), frames - 1)
        end = self.check_markers(name, self.screenshot(name), frames - 1)
        moved = max(math.dist(start[k], end[k]) for k in start)
        self.assertGreater(moved, 3 * self.view("markerRadius"), f"{name}: markers did not move")
        slider.send_keys(Keys.HOME)
        slider.send_keys(Keys.ARROW_RIGHT)
        self.assertEqual(self.view("frame"), 1)
        self.check_quiet(name, self.driver.current_url)

    # ---- the folders -----------------------------------------------------------------
    def test_homing(self):
        self.check_run("homing", 1)
        summary = json.load(open(os.path.join(self.folders["homing"], "summary.json")))
        self.assertEqual(self.view("meta.anchors"), summary["anchors"])
        # V at the last frame is metrics.csv's last value of each agent.
        metrics = read_csv(os.path.join(self.folders["homing"], "metrics.csv"))
        frames = self.view("frames")
        for k in range(self.view("agents")):
            last = [float(r["V"]) for r in metrics if int(r["agent"]) == k][-1]
            self.assertTrue(close(self.view(f"metricAt({frames - 1}, {k})"), last, 1e-6 * max(1, abs(last))))

    def test_formation(self):
        self.check_run("formation", 1)
        self.assertIn("heading", self.view("meta.channels"))
        # The target shape aligned onto the final positions (the page's Kabsch) is the inverse of
        # the run's own fit, aligned = R X + t: X_eq moved back is R^T (X_eq - t).
        summary = json.load(open(os.path.join(self.folders["formation"], "summary.json")))
        R, tr = summary["alignment"]["rotation"], summary["alignment"]["translation"]
        shape = self.view("alignedShape(arguments[0])", self.view("frames") - 1)
        for k, q in enumerate(summary["target"]):
            expected = [sum(R[j][i] * (q[j] - tr[j]) for j in range(2)) for i in range(2)]
            for i in range(2):
                self.assertTrue(close(shape[k][i], expected[i], 1e-4 * 10),
                                f"aligned target {k}[{i}]: page {shape[k][i]}, from summary.json {expected[i]}")

    def test_homing_3d(self):
        self.check_run("homing3d", 2)
        self.assertEqual(self.view("paneAxes(1)"), [0, 2])

    def check_sweep(self, name):
        self.open_page(name)
        rows = read_csv(os.path.join(self.folders[name], "roa.csv"))
        self.assertEqual(self.view("rows"), len(rows))
        image = self.screenshot(name)
        page = self.driver.execute_script("""
            const v = window.dcouplingView, out = [];
            for (let i = 0; i < v.rows; ++i) out.push([v.value(i), v.rowToPixel(i), v.colourOf(v.value(i))]);
            return {rows: out, axes: v.axes.length};""")
        checked = 0
        for i, r in enumerate(rows):
            value, pixel, colour = page["rows"][i]
            self.assertTrue(close(value, float(r["diverged_fraction"]), 1e-12))
            if r["predicted_stable"] != "1" and page["axes"] == 2:
                continue  # hatched cell
            self.assert_colour_at(image, pixel, colour, f"{name}: row {i}", tol=30)
            checked += 1
        self.assertGreater(checked, 0)
        # A click on a point shows its numbers.
        i = len(rows) // 2
        canvas = self.driver.find_element(By.ID, "dcv-canvas")
        rect = self.driver.execute_script("return arguments[0].getBoundingClientRect().toJSON()", canvas)
        x, y = self.view(f"rowToPixel({i})")
        ActionChains(self.driver).move_to_element_with_offset(
            canvas, int(x - rect["left"] - rect["width"] / 2), int(y - rect["top"] - rect["height"] / 2)).click().perform()
        self.assertEqual(self.view("selected"), i)
        text = self.driver.find_element(By.ID, "dcv-info").text
        self.assertIn("trials = " + rows[i]["trials"], text)
        self.assertIn("diverged = " + rows[i]["diverged"], text)
        self.screenshot(name + "-selected")
        self.check_quiet(name, self.driver.current_url)

    def test_sweep_curve(self):
        self.check_sweep("sweep_curve")
        self.assertEqual(self.view("axes"), ["rotation_deg"])

    def test_sweep_map(self):
        self.check_sweep("sweep_map")
        self.assertEqual(self.view("axes"), ["rotation_deg", "perturbation"])


if __name__ == "__main__":
    unittest.main(argv=[sys.argv[0], "-v"])
