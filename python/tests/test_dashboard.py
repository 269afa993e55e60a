"""The dashboard as an experimenter meets it: `uee control --dashboard` and `uee dashboard LOG` in
headless Chromium (Debian's, as the report test), driven over the DevTools protocol: the page loads
with no request leaving the server, shows each decision within 1 s, pause holds the setting, a
marker lands in the log, end ends the session; requests without the token or from another origin
are refused; the finished session's page shows the live page's timeline. Screenshots are kept in
target/test-artefacts/."""
import base64
import json
import os
import shutil
import subprocess
import threading
import time
import urllib.error
import urllib.request
from pathlib import Path

import numpy as np
import pytest
import websocket

from test_features import ROOT, config_text, task
from test_live_samples import sample_lines, uee_bin

ARTEFACTS = ROOT / "target" / "test-artefacts"


def chromium():
    found = shutil.which("chromium") or shutil.which("chromium-browser")
    if not found and os.environ.get("UEE_SKIP_BROWSER"):
        pytest.skip("no chromium and UEE_SKIP_BROWSER is set")
    assert found, "no chromium on PATH: install Debian's chromium (as .ci/run does) or set UEE_SKIP_BROWSER=1"
    return found


class Browser:
    """Headless Chromium and one page, over the DevTools protocol."""

    def __init__(self, profile):
        self.proc = subprocess.Popen([chromium(), "--headless", "--no-sandbox", "--disable-gpu", "--no-first-run",
                                      "--disable-background-networking", "--disable-component-update", "--disable-sync",
                                      "--window-size=1280,800", "--remote-debugging-port=0",
                                      f"--user-data-dir={profile}", "about:blank"],
                                     stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        port_file = Path(profile) / "DevToolsActivePort"
        for _ in range(200):
            if port_file.exists() and port_file.read_text().strip():
                break
            time.sleep(0.05)
        port = port_file.read_text().split()[0]
        pages = json.load(urllib.request.urlopen(f"http://127.0.0.1:{port}/json"))
        page = next(p for p in pages if p["type"] == "page")
        self.ws = websocket.create_connection(page["webSocketDebuggerUrl"], timeout=30, suppress_origin=True)
        self.n, self.requests, self.errors = 0, [], []
        self.call("Network.enable")
        self.call("Runtime.enable")
        self.call("Page.enable")

    def call(self, method, **params):
        self.n += 1
        self.ws.send(json.dumps({"id": self.n, "method": method, "params": params}))
        while True:
            m = json.loads(self.ws.recv())
            if m.get("method") == "Network.requestWillBeSent":
                self.requests.append(m["params"]["request"]["url"])
            elif m.get("method") == "Runtime.exceptionThrown":
                self.errors.append(m["params"]["exceptionDetails"])
            if m.get("id") == self.n:
                assert "error" not in m, m
                return m["result"]

    def js(self, expression):
        r = self.call("Runtime.evaluate", expression=expression, returnByValue=True, awaitPromise=True)
        assert "exceptionDetails" not in r, r
        return r["result"].get("value")

    def until(self, expression, timeout=5.0):
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            r = self.call("Runtime.evaluate", expression=expression, returnByValue=True)
            # While the page loads, its elements may not be there yet.
            v = None if "exceptionDetails" in r else r["result"].get("value")
            if v:
                return v
            time.sleep(0.02)
        raise AssertionError(f"not within {timeout} s: {expression}")

    def screenshot(self, name):
        ARTEFACTS.mkdir(parents=True, exist_ok=True)
        png = base64.b64decode(self.call("Page.captureScreenshot", format="png")["data"])
        (ARTEFACTS / name).write_bytes(png)
        assert len(png) > 20000, len(png)

    def close(self):
        self.ws.close()
        self.proc.kill()
        self.proc.wait()


def url_of(proc, what):
    """The URL a uee process prints on stderr (read up to it)."""
    for _ in range(200):
        line = proc.stderr.readline()
        if "http://" in line:
            return line.split()[-1] if what == "control" else line.split(" at ")[1].split()[0]
    raise AssertionError("no URL printed")


def post(url, action, token=None, origin=None, body=b"{}"):
    base = url.split("/?")[0]
    req = urllib.request.Request(f"{base}/api/{action}", data=body, method="POST")
    if token:
        req.add_header("X-UEE-Token", token)
    if origin:
        req.add_header("Origin", origin)
    try:
        with urllib.request.urlopen(req, timeout=5) as r:
            return r.status, r.read().decode()
    except urllib.error.HTTPError as e:
        return e.code, e.read().decode()


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("dashboard")
    lines = sample_lines(*task(np.random.default_rng(5), 40.0, 250.0))
    (tmp / "config.toml").write_text(config_text(250.0))
    return tmp, lines


def test_the_live_page_follows_the_session_and_its_controls_act(recording, tmp_path):
    tmp, lines = recording
    log = tmp_path / "log.jsonl"
    proc = subprocess.Popen([uee_bin(), "control", "--config", tmp / "config.toml", "--log", log, "--dashboard"],
                            stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, bufsize=1)
    url = url_of(proc, "control")
    token = url.split("token=")[1]
    base = url.split("/?")[0]
    assert url.startswith("http://127.0.0.1:"), url
    got = []

    def read():
        for line in proc.stdout:
            got.append((time.monotonic(), json.loads(line)))

    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    browser = Browser(tmp_path / "profile")
    try:
        browser.call("Page.navigate", url=url)
        browser.until("document.getElementById('status').textContent.startsWith('live')")
        # Access: no token, a wrong one, another origin, another host: refused.
        wrong = ("1" if token[0] == "0" else "0") + token[1:]
        for bad in [f"{base}/", f"{base}/?token={wrong}", f"{base}/events"]:
            with pytest.raises(urllib.error.HTTPError) as e:
                urllib.request.urlopen(bad, timeout=5)
            assert e.value.code == 403, bad
        assert post(url, "pause")[0] == 403
        assert post(url, "pause", token, origin="http://evil.example")[0] == 403
        req = urllib.request.Request(url, headers={"Host": "attacker.example:80"})
        with pytest.raises(urllib.error.HTTPError) as e:
            urllib.request.urlopen(req, timeout=5)
        assert e.value.code == 403

        # The samples, a second at a time, a quarter second apart: each decision on the page within 1 s.
        first = float(json.loads(lines[0])["t"])
        by_second = {}
        for line in lines:
            by_second.setdefault(int(json.loads(line)["t"] - first), []).append(line)
        delays, paused_at, marked = [], None, False
        for second in sorted(by_second):
            proc.stdin.write("\n".join(by_second[second]) + "\n")
            proc.stdin.flush()
            time.sleep(0.25)
            for k, (came, d) in enumerate(list(got)):
                if k < len(delays):
                    continue
                browser.until(f"Number(document.getElementById('decisions').textContent) >= {k + 1}", timeout=1.0)
                delays.append(time.monotonic() - came)
            if second == 10:
                # A client that goes away and comes back (a reload) changes nothing, and is sent
                # the history again.
                browser.call("Page.reload")
                browser.until(f"Number(document.getElementById('decisions').textContent) === {len(got)}")
            if second == 20:
                browser.js("document.getElementById('pause').click()")
                browser.until("document.getElementById('control-said').textContent === 'pause: done'")
                paused_at = len(got)
            if second == 22 and not marked:
                browser.js("document.getElementById('note').value = 'operator sneezed'")
                browser.js("document.getElementById('mark').click()")
                browser.until("document.getElementById('control-said').textContent === 'marker: done'")
                marked = True
            if second == 30:
                browser.until("document.getElementById('held').dataset.held === 'true'")
                browser.screenshot("dashboard-live-paused.png")
                browser.js("document.getElementById('resume').click()")
                browser.until("document.getElementById('control-said').textContent === 'resume: done'")
                resumed_at = len(got)
        assert len(delays) >= 25 and max(delays) < 1.0, delays
        decided = [d for _, d in got]
        # Paused: every decision from the pause to the resume held, none a choice; a choice after.
        held = decided[paused_at + 1:resumed_at]
        assert len(held) >= 5 and all(d.get("held") and not d["choice_step"] for d in held), held
        assert not any(d.get("held") for d in decided[resumed_at + 1:])
        browser.until("document.getElementById('held').dataset.held === 'false'")
        browser.until(f"document.getElementById('setting').dataset.setting === '{decided[-1]['setting']}'")
        browser.screenshot("dashboard-live.png")
        live_timeline = browser.js("ueeDashboard.state().decisions.map(d => [d.t, d.setting, !!d.held])")
        # Nothing was fetched but from the server itself (the page, its events, its controls).
        assert browser.requests and all(r.startswith(base + "/") for r in browser.requests), browser.requests
        assert not browser.errors, browser.errors
        # End, from the page (two presses): the session closes, its summary says so.
        browser.js("document.getElementById('end').click()")
        browser.js("document.getElementById('end').click()")
        assert proc.wait(timeout=10) == 0
    finally:
        browser.close()
        if proc.poll() is None:
            proc.kill()
    records = [json.loads(l) for l in log.read_text().splitlines()]
    events = [(r["event"], r["detail"], r["hold"]) for r in records if r["kind"] == "event"]
    assert events == [("pause", "paused from the dashboard", True), ("marker", "operator sneezed", True),
                      ("resume", "resumed from the dashboard", False)], events
    assert records[-1]["kind"] == "summary" and records[-1]["ended"] == "ended", records[-1]
    replay = subprocess.run([uee_bin(), "replay", log], capture_output=True, text=True)
    assert replay.returncode == 0, replay.stderr
    assert [d["setting"] for d in decided] == [t[1] for t in live_timeline]

    # The finished session's page shows the same timeline, and its slider moves through it.
    view = subprocess.Popen([uee_bin(), "dashboard", log], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    browser = Browser(tmp_path / "profile2")
    try:
        url = url_of(view, "dashboard")
        assert post(url, "pause", url.split("token=")[1], origin=url.split("/?")[0])[0] == 409
        browser.call("Page.navigate", url=url)
        browser.until("document.getElementById('status').textContent.startsWith('ended: ended')")
        assert browser.js("ueeDashboard.state().decisions.map(d => [d.t, d.setting, !!d.held])") == live_timeline
        browser.js("const c = document.getElementById('cursor'); c.value = 9; c.dispatchEvent(new Event('input'))")
        browser.until("document.getElementById('decisions').textContent === '10'")
        browser.screenshot("dashboard-finished.png")
        assert not browser.errors, browser.errors
    finally:
        browser.close()
        view.terminate()
        assert view.wait(timeout=10) == 0


def test_a_python_session_serves_the_same_page(recording, tmp_path):
    import uee
    tmp, lines = recording
    with pytest.raises(TypeError, match="dashboard"):
        uee.LiveController(str(tmp / "config.toml"), dashboard=3)
    with pytest.raises(ValueError, match="dashboard"):
        uee.LiveController(str(tmp / "config.toml"), dashboard="nowhere")
    live = uee.LiveController(str(tmp / "config.toml"), log=tmp_path / "log.jsonl", dashboard=True)
    url = live.dashboard_url
    assert url.startswith("http://127.0.0.1:") and "token=" in url, url
    decided = [d for line in lines[:len(lines) // 2] for d in live.push_line(line)]
    assert len(decided) >= 10
    browser = Browser(tmp_path / "profile")
    try:
        browser.call("Page.navigate", url=url)
        browser.until(f"document.getElementById('decisions').textContent === '{len(decided)}'")
        assert browser.js("ueeDashboard.state().decisions.map(d => d.setting)") == [d["setting"] for d in decided]
        browser.js("document.getElementById('end').click()")
        browser.js("document.getElementById('end').click()")
        browser.until("document.getElementById('status').textContent.startsWith('ended: ended')")
        assert not browser.errors, browser.errors
    finally:
        browser.close()
    # Ended from the page: the session takes no more lines.
    with pytest.raises(ValueError, match="closed"):
        live.push_line(lines[len(lines) // 2])
    records = [json.loads(l) for l in (tmp_path / "log.jsonl").read_text().splitlines()]
    assert records[-1]["ended"] == "ended", records[-1]
