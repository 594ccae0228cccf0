#!/usr/bin/env python3
"""Open a Snakemake HTML report in headless Chromium and check it like a reader would.

    python scripts/report_browser_check.py results/report.html --screenshot results/report.png

Drives Debian's Chromium through the DevTools protocol over a pipe
(``--remote-debugging-pipe``: JSON messages separated by NUL bytes on file descriptors
3 and 4), so it needs nothing beyond the standard library: no websocket client, no
chromedriver. Installs the ``chromium`` package with apt-get when it is missing and this
runs as root (``--no-install`` turns that off).

Snakemake's report is a single-page app: the figures and tables live as data URIs in a
JavaScript object and only reach the DOM when a reader opens them. So the check clicks
through the page as a reader does: every category of the navigation bar, every
subcategory, and the view button of every result, and then looks at what the rendered
DOM contains: the result's file name in the listing, and a decoded image (``<img>`` with
a natural width) or an ``<iframe>`` whose own document has content (a ``<table>`` for a
table). Meanwhile it records every request the page and its frames make and every
console error, uncaught exception and browser log error.

Prints a JSON summary (also written with ``--json``) and exits 1 when a check fails:

- ``requests``: every URL requested; ``network_requests``: those not file:, data:,
  blob: or about: (must be empty);
- ``console_errors``: console.error/assert calls, uncaught exceptions, log errors;
- ``embedded``: the results the report embeds, path -> category, subcategory, mime type;
- ``rendered``: the results found in the DOM, path -> category, subcategory, kind
  (``img`` or ``html``), ``ok`` and what was seen;
- ``problems``: the failed checks, in words.
"""

from __future__ import annotations

import argparse
import json
import os
import queue
import shutil
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

# Flags for a root user in a container: no sandbox (needs user namespaces), no GPU, and
# no traffic of the browser's own (component updates, sync, QUIC probes, field trials).
CHROMIUM_FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--no-default-browser-check",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--disable-extensions",
    "--disable-default-apps",
    "--disable-dev-shm-usage",
    "--mute-audio",
    "--window-size=1600,1000",
]
LOCAL_SCHEMES = ("file:", "data:", "blob:", "about:")
VERBOSE = False


def progress(msg: str) -> None:
    if VERBOSE:
        print(f"[{time.strftime('%H:%M:%S')}] {msg}", file=sys.stderr, flush=True)


def find_chromium() -> str | None:
    for name in ("chromium", "chromium-browser", "google-chrome"):
        path = shutil.which(name)
        if path:
            return path
    return None


def ensure_chromium(install: bool = True) -> str:
    """Path of a Chromium binary; installs Debian's ``chromium`` if it is missing
    (``scripts/install_infra_packages.sh``: root and apt-get)."""
    path = find_chromium()
    if path:
        return path
    if not install:
        raise RuntimeError("chromium is not installed (Debian: apt-get install chromium)")
    script = Path(__file__).with_name("install_infra_packages.sh")
    res = subprocess.run(["bash", str(script), "chromium"], stdout=subprocess.DEVNULL)
    path = find_chromium()
    if res.returncode != 0 or not path:
        raise RuntimeError(f"chromium is not installed and {script.name} could not install it "
                           f"(exit code {res.returncode}); on Debian: apt-get install chromium")
    return path


def _dup_high(fd: int) -> int:
    """A copy of ``fd`` numbered 10 or more; closes ``fd``."""
    import fcntl

    high = fcntl.fcntl(fd, fcntl.F_DUPFD_CLOEXEC, 10)
    os.close(fd)
    return high


class DevTools:
    """A DevTools-protocol client over Chromium's ``--remote-debugging-pipe``."""

    def __init__(self, chromium: str, user_data_dir: str, extra_flags: tuple[str, ...] = ()):
        cmd_r, self._cmd_w = os.pipe()  # we write commands, Chromium reads them as fd 3
        self._resp_r, resp_w = os.pipe()  # Chromium writes replies and events on fd 4
        # Move the browser's ends above 9 so that the redirections below cannot clash
        # with the numbers 3 and 4 themselves.
        cmd_r, resp_w = (_dup_high(fd) for fd in (cmd_r, resp_w))
        args = [chromium, *CHROMIUM_FLAGS, *extra_flags, f"--user-data-dir={user_data_dir}",
                "--remote-debugging-pipe", "about:blank"]
        # bash puts the two pipe ends on fds 3 and 4 of the exec'd browser.
        shell = f'exec "$@" 3<&{cmd_r} 4>&{resp_w} {cmd_r}<&- {resp_w}>&-'
        self.stderr = tempfile.TemporaryFile()
        self.proc = subprocess.Popen(["bash", "-c", shell, "bash", *args], pass_fds=(cmd_r, resp_w),
                                     stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                                     stderr=self.stderr, start_new_session=True)
        os.close(cmd_r)
        os.close(resp_w)
        self._next_id = 0
        self._replies: dict[int, queue.Queue] = {}
        self._lock = threading.Lock()
        self.events: list[dict[str, Any]] = []
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self) -> None:
        buf = b""
        with os.fdopen(self._resp_r, "rb", buffering=0) as f:
            while True:
                chunk = f.read(1 << 16)
                if not chunk:
                    break
                buf += chunk
                while b"\0" in buf:
                    raw, buf = buf.split(b"\0", 1)
                    msg = json.loads(raw)
                    if "id" in msg:
                        with self._lock:
                            q = self._replies.get(msg["id"])
                        if q is not None:
                            q.put(msg)
                    else:
                        self.events.append(msg)

    def send(self, method: str, params: dict | None = None, session: str | None = None,
             timeout: float = 60) -> dict[str, Any]:
        with self._lock:
            self._next_id += 1
            mid = self._next_id
            q: queue.Queue = queue.Queue()
            self._replies[mid] = q
        msg: dict[str, Any] = {"id": mid, "method": method, "params": params or {}}
        if session:
            msg["sessionId"] = session
        os.write(self._cmd_w, json.dumps(msg).encode() + b"\0")
        try:
            reply = q.get(timeout=timeout)
        except queue.Empty:
            raise TimeoutError(f"no reply to {method} within {timeout} s") from None
        if "error" in reply:
            raise RuntimeError(f"{method}: {reply['error']}")
        return reply.get("result", {})

    def close(self) -> None:
        try:
            self.send("Browser.close", timeout=10)
        except Exception:
            pass
        try:
            self.proc.wait(timeout=15)
        except subprocess.TimeoutExpired:
            os.killpg(self.proc.pid, 9)
            self.proc.wait()
        os.close(self._cmd_w)


# JavaScript run in the page. Clicks are DOM clicks on the app's own links (React
# listens on the root), found by their visible text.
JS_HELPERS = r"""
window.__ddcheck = {
  navLinks: () => Array.from(document.querySelectorAll('nav a')),
  clickText: function (text) {
    const a = this.navLinks().find(a => a.textContent.trim() === text);
    if (!a) return false;
    a.click();
    return true;
  },
  home: function () {
    const crumb = document.querySelector('nav ol li a');
    if (crumb) crumb.click();
    return !!crumb;
  },
  menuItems: () => Array.from(document.querySelectorAll('nav ul li a span')).map(s => s.textContent.trim()),
  resultRows: function () {
    return Array.from(document.querySelectorAll('nav table tbody tr')).map(tr => {
      const tds = tr.querySelectorAll('td');
      return tds.length ? tds[0].textContent.trim() : '';
    });
  },
  openRow: function (i) {
    const tr = document.querySelectorAll('nav table tbody tr')[i];
    const a = tr && tr.querySelector('td:last-child a');
    if (!a) return false;
    a.click();
    return true;
  },
  // What the content pane shows, if it is the result at `path` (same data URI).
  content: function (path) {
    const uri = results[path] && results[path].data_uri;
    const img = document.querySelector('div.grow img');
    if (img && img.src === uri) return {kind: 'img', complete: img.complete,
                                        width: img.naturalWidth, height: img.naturalHeight};
    const f = document.querySelector('div.grow iframe');
    if (f && f.src === uri) return {kind: 'html'};
    return null;
  },
};
true
"""  # noqa: E501


class ReportPage:
    """One page target of the browser, with the domains the check listens to enabled."""

    def __init__(self, dt: DevTools):
        self.dt = dt
        targets = dt.send("Target.getTargets")["targetInfos"]
        page = next(t for t in targets if t["type"] == "page")
        self.session = dt.send("Target.attachToTarget",
                               {"targetId": page["targetId"], "flatten": True})["sessionId"]
        self.sessions = {self.session}
        for domain in ("Page", "Runtime", "Network", "Log"):
            self.call(f"{domain}.enable")
        # Frames in another process (out-of-process iframes) get sessions of their own:
        # attach to them too so that their requests and errors are seen.
        self.call("Target.setAutoAttach",
                  {"autoAttach": True, "waitForDebuggerOnStart": True, "flatten": True})

    def call(self, method: str, params: dict | None = None, timeout: float = 60) -> dict:
        return self.dt.send(method, params, self.session, timeout)

    def service_child_sessions(self) -> None:
        for ev in list(self.dt.events):
            if ev.get("method") == "Target.attachedToTarget":
                sid = ev["params"]["sessionId"]
                if sid in self.sessions:
                    continue
                self.sessions.add(sid)
                for domain in ("Runtime", "Network", "Log"):
                    try:
                        self.dt.send(f"{domain}.enable", None, sid, timeout=10)
                    except RuntimeError:
                        pass
                try:
                    self.dt.send("Runtime.runIfWaitingForDebugger", None, sid, timeout=10)
                except RuntimeError:
                    pass

    def js(self, expr: str, timeout: float = 60) -> Any:
        res = self.call("Runtime.evaluate",
                        {"expression": expr, "returnByValue": True, "awaitPromise": True},
                        timeout)
        if "exceptionDetails" in res:
            raise RuntimeError(f"page script failed: {res['exceptionDetails']}")
        return res["result"].get("value")

    def wait_for(self, expr: str, timeout: float = 20, interval: float = 0.1) -> Any:
        t0 = time.monotonic()
        while True:
            self.service_child_sessions()
            value = self.js(expr)
            if value:
                return value
            if time.monotonic() - t0 > timeout:
                return value
            time.sleep(interval)

    def frame_text(self, url: str, timeout: float = 20) -> dict[str, Any]:
        """Text and table count of the child frame showing ``url`` (the iframe's src)."""
        t0 = time.monotonic()
        last: dict[str, Any] = {}
        while time.monotonic() - t0 < timeout:
            self.service_child_sessions()
            tree = self.call("Page.getFrameTree")["frameTree"]
            frames = [c["frame"] for c in tree.get("childFrames", [])
                      if c["frame"].get("url") == url]
            if frames:
                frame = frames[-1]
                ctx = self.call("Page.createIsolatedWorld",
                                {"frameId": frame["id"],
                                 "worldName": "ddcheck"})["executionContextId"]
                res = self.call("Runtime.evaluate", {
                    "expression": "({ready: document.readyState,"
                                  " tables: document.querySelectorAll('table').length,"
                                  " rows: document.querySelectorAll('tr').length,"
                                  " text: (document.body ? document.body.innerText : '')"
                                  ".slice(0, 200)})",
                    "contextId": ctx, "returnByValue": True})
                last = res.get("result", {}).get("value") or {}
                if last.get("ready") == "complete" and last.get("text"):
                    return last
            time.sleep(0.1)
        return last


def check_report(report: Path, screenshot: Path | None, chromium: str,
                 load_timeout: float = 60) -> dict[str, Any]:
    problems: list[str] = []
    rendered: dict[str, dict[str, Any]] = {}
    embedded: dict[str, dict[str, Any]] = {}
    version = None
    with tempfile.TemporaryDirectory(prefix="ddcheck-chromium-") as user_dir:
        dt = DevTools(chromium, user_dir)
        try:
            version = dt.send("Browser.getVersion")["product"]
            progress(f"started {version}")
            page = ReportPage(dt)
            progress("attached to the page")
            url = report.resolve().as_uri()
            page.call("Page.navigate", {"url": url})
            # The app is up when the navigation bar lists its menu (React has rendered).
            ok = page.wait_for("document.querySelectorAll('nav ul li a').length > 0 && "
                               "document.readyState === 'complete'", timeout=load_timeout)
            if not ok:
                problems.append(f"the report app did not render within {load_timeout} s")
                raise _Abort
            progress("report rendered")
            page.js(JS_HELPERS)
            embedded = page.js(
                "Object.fromEntries(Object.entries(categories).flatMap(([c, subs]) => "
                "Object.entries(subs).flatMap(([s, paths]) => paths.map(p => "
                "[p, {category: c, subcategory: s, mime: results[p].mime_type}]))))")
            menu = page.js("__ddcheck.menuItems()")
            if screenshot is not None:
                time.sleep(1.0)  # let the navigation bar's CSS transitions finish
                _screenshot(page, screenshot)
            categories = sorted({v["category"] for v in embedded.values()})
            for cat in categories:
                subs = sorted({v["subcategory"] for v in embedded.values() if v["category"] == cat})
                if cat not in menu:
                    problems.append(f"category {cat!r} is not in the navigation menu {menu}")
                    continue
                for sub in subs:
                    page.js("__ddcheck.home()")
                    page.wait_for(f"__ddcheck.menuItems().includes({json.dumps(cat)})")
                    page.js(f"__ddcheck.clickText({json.dumps(cat)})")
                    if len(subs) > 1:
                        # a category with several subcategories lists them first
                        if not page.wait_for(f"__ddcheck.menuItems().includes({json.dumps(sub)})"):
                            problems.append(f"subcategory {sub!r} of {cat!r} is not listed")
                            continue
                        page.js(f"__ddcheck.clickText({json.dumps(sub)})")
                    rows = page.wait_for("__ddcheck.resultRows().length ? "
                                         "__ddcheck.resultRows() : null")
                    if not rows:
                        problems.append(f"{cat!r} / {sub!r} lists no results")
                        continue
                    progress(f"{cat} / {sub}: {len(rows)} results")
                    for i, path in enumerate(rows):
                        entry = {"category": cat, "subcategory": sub}
                        page.js(f"__ddcheck.openRow({i})")
                        content = page.wait_for(
                            "(c => c && (c.kind === 'html' || c.complete) ? c : null)"
                            f"(__ddcheck.content({json.dumps(path)}))",
                            timeout=20) or {"kind": None}
                        entry.update(content)
                        if content["kind"] == "img":
                            entry["ok"] = content["width"] > 0 and content["height"] > 0
                        elif content["kind"] == "html":
                            frame = page.frame_text(
                                page.js(f"results[{json.dumps(path)}].data_uri"))
                            entry["frame"] = frame
                            want_table = "/tables/" in path
                            entry["ok"] = bool(frame.get("text")) and (
                                not want_table or frame.get("tables", 0) > 0)
                        else:
                            entry["ok"] = False
                        if not entry["ok"]:
                            problems.append(f"{path}: opened but not shown: {content}")
                        rendered[path] = entry
            if screenshot is not None:
                # the last result opened, as a second picture beside the overview
                _screenshot(page,
                            screenshot.with_name(screenshot.stem + "_last" + screenshot.suffix))
            page.service_child_sessions()
        except _Abort:
            pass
        finally:
            dt.close()
            dt.stderr.seek(0)
            stderr_tail = dt.stderr.read().decode(errors="replace")[-4000:]

    requests = []
    errors = []
    for ev in dt.events:
        m, p = ev.get("method"), ev.get("params", {})
        if m == "Network.requestWillBeSent":
            requests.append(p["request"]["url"])
        elif m == "Runtime.consoleAPICalled" and p.get("type") in ("error", "assert"):
            errors.append("console." + p["type"] + ": " + " ".join(
                str(a.get("value", a.get("description", ""))) for a in p.get("args", [])))
        elif m == "Runtime.exceptionThrown":
            d = p.get("exceptionDetails", {})
            errors.append("exception: "
                          + str(d.get("exception", {}).get("description") or d.get("text")))
        elif m == "Log.entryAdded" and p.get("entry", {}).get("level") == "error":
            e = p["entry"]
            errors.append(f"log {e.get('source')}: {e.get('text')} {e.get('url', '')}")
    network = [u for u in requests if not u.startswith(LOCAL_SCHEMES)]
    if network:
        problems.append(f"network requests: {network}")
    if errors:
        problems.append(f"console errors: {errors}")
    for path in embedded:
        if path not in rendered:
            problems.append(f"{path} is embedded in the report but was not found in the page")
    return {
        "report": str(report), "chromium": version,
        "requests": [u[:120] for u in requests], "network_requests": network,
        "console_errors": errors, "embedded": embedded, "rendered": rendered,
        "screenshot": str(screenshot) if screenshot else None, "problems": problems,
        "chromium_stderr_tail": stderr_tail if problems else "",
    }


class _Abort(Exception):
    pass


def _screenshot(page: ReportPage, path: Path) -> None:
    import base64

    data = page.call("Page.captureScreenshot", {"format": "png"})["data"]
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(base64.b64decode(data))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("report", type=Path)
    ap.add_argument("--screenshot", type=Path, help="PNG of the report's first page")
    ap.add_argument("--json", type=Path, help="write the summary here too")
    ap.add_argument("--chromium", help="browser binary (default: chromium on PATH)")
    ap.add_argument("--no-install", action="store_true", help="never apt-get install chromium")
    ap.add_argument("--load-timeout", type=float, default=60)
    ap.add_argument("-v", "--verbose", action="store_true", help="progress on stderr")
    args = ap.parse_args(argv)
    global VERBOSE
    VERBOSE = args.verbose
    chromium = args.chromium or ensure_chromium(install=not args.no_install)
    summary = check_report(args.report, args.screenshot, chromium, args.load_timeout)
    text = json.dumps(summary, indent=2)
    if args.json:
        args.json.write_text(text)
    print(text)
    for p in summary["problems"]:
        print("PROBLEM:", p, file=sys.stderr)
    return 1 if summary["problems"] else 0


if __name__ == "__main__":
    sys.exit(main())
