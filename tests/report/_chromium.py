"""Ask headless Chromium (Debian's ``chromium`` package) what a page shows: whether every
<img> decoded and how many tables there are. The page is a copy of the report with one
inline script added by this helper (the report itself has none); ``--dump-dom`` prints the
DOM after the load event, into which the script has written its answer."""

from __future__ import annotations

import html
import json
import re
import shutil
import subprocess
import tempfile
from pathlib import Path

#: the machine's network is closed: without these Chromium floods refused connections
FLAGS = ("--headless", "--no-sandbox", "--disable-gpu", "--no-first-run", "--disable-background-networking",
         "--disable-component-update", "--disable-sync", "--dump-dom")
NAMES = ("chromium", "chromium-browser")
MISSING = "Chromium not found (Debian's chromium package; .ci/run installs it): report.html was not rendered"

PROBE = """<script>window.addEventListener("load", function () {
  var imgs = Array.from(document.images).map(function (i) {
    return {title: i.title, decoded: i.complete && i.naturalWidth > 0, width: i.naturalWidth}; });
  var out = document.createElement("pre"); out.id = "flexrbo-probe";
  out.textContent = JSON.stringify({images: imgs, tables: document.querySelectorAll("table").length,
                                    title: document.title});
  document.body.appendChild(out); });</script>"""
_ANSWER = re.compile(r'<pre id="flexrbo-probe">(.*?)</pre>', re.S)


def find_chromium() -> str | None:
    return next((p for p in map(shutil.which, NAMES) if p), None)


def probe(page: Path, timeout_s: float = 120.0) -> dict:
    """What Chromium shows of the HTML file ``page``: {"images": [{title, decoded,
    width}], "tables": n, "title": str}."""
    exe = find_chromium()
    if exe is None:
        raise FileNotFoundError(MISSING)
    text = page.read_text(encoding="utf-8")
    if "</body>" not in text:
        raise ValueError(f"{page} has no </body>")
    with tempfile.TemporaryDirectory(prefix="flexrbo-chromium-") as tmp:
        copy = Path(tmp) / "probe.html"
        copy.write_text(text.replace("</body>", PROBE + "</body>", 1), encoding="utf-8")
        r = subprocess.run([exe, *FLAGS, f"--user-data-dir={Path(tmp) / 'profile'}", copy.as_uri()],
                           capture_output=True, text=True, timeout=timeout_s)
    m = _ANSWER.search(r.stdout)
    if m is None:
        raise RuntimeError(f"Chromium gave no answer (exit {r.returncode}): {r.stderr[-2000:]}")
    return json.loads(html.unescape(m.group(1)))
