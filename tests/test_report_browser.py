"""``results/report.html`` (``make reproduce``) opened in a real browser: headless Chromium.

Loaded from disk through Playwright driving the machine's Chromium (``/usr/bin/chromium``,
or ``$CHROMIUM``; ``.ci/run`` installs it): every image loads (``naturalWidth > 0``), no
console error or failed request is logged, every local link resolves, the headings and tables
of the report are there (against the Markdown it was made from, ``report.md``). A screenshot
of the first screen is kept beside the report (``report_screenshot.png``; its path is printed).

The report used is ``results/report.html`` when it is newer than everything it is made from
(docs/scripts, scenarios, gains, FMUs, orchestrator, synthesis); otherwise it is made afresh
by ``python docs/scripts/reproduce.py --out results`` (what ``make reproduce`` runs, about a
minute), so that a fresh checkout (CI) tests the current report.
"""
from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path
from urllib.parse import unquote, urlparse

import pytest

ROOT = Path(__file__).resolve().parents[1]
CHROMIUM = os.environ.get("CHROMIUM", "/usr/bin/chromium")
FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync"]
INPUTS = ("docs/scripts", "scenarios", "gains", "fmus", "orchestrator", "synthesis")


def _newest_input():
    return max(p.stat().st_mtime for d in INPUTS for p in (ROOT / d).rglob("*") if p.is_file())


@pytest.fixture(scope="module")
def report():
    """(report.html, report.md) of the current sources."""
    html = ROOT / "results" / "report.html"
    if html.is_file() and html.stat().st_mtime >= _newest_input():
        return html, html.with_suffix(".md")
    out = ROOT / "results"          # where its relative links (../docs/...) resolve
    print("\nresults/report.html missing or older than its sources: running "
          "docs/scripts/reproduce.py --out results (make reproduce)")
    r = subprocess.run([sys.executable, str(ROOT / "docs" / "scripts" / "reproduce.py"),
                        "--out", str(out)], cwd=ROOT, capture_output=True, text=True,
                       timeout=1800)
    assert r.returncode == 0, r.stderr[-3000:]
    return out / "report.html", out / "report.md"


@pytest.fixture(scope="module")
def page(report, tmp_path_factory):
    """The loaded page, with what the browser logged."""
    if not Path(CHROMIUM).is_file() and not shutil.which(CHROMIUM):
        pytest.fail(f"Chromium not found at {CHROMIUM} (apt-get install chromium; .ci/run "
                    "installs it; or set $CHROMIUM)")
    from playwright.sync_api import sync_playwright
    html, _ = report
    log = {"console": [], "failed": [], "errors": []}
    profile = tmp_path_factory.mktemp("chromium-profile")     # a fresh --user-data-dir
    with sync_playwright() as p:
        ctx = p.chromium.launch_persistent_context(
            str(profile), executable_path=CHROMIUM, headless=True, args=FLAGS,
            viewport={"width": 1280, "height": 900})
        try:
            pg = ctx.new_page()
            pg.on("console", lambda m: log["console"].append((m.type, m.text)))
            pg.on("pageerror", lambda e: log["errors"].append(str(e)))
            pg.on("requestfailed", lambda r: log["failed"].append(r.url))
            pg.goto(html.as_uri(), wait_until="load")
            pg.wait_for_function("Array.from(document.images).every(i => i.complete)")
            shot = html.with_name("report_screenshot.png")
            pg.screenshot(path=str(shot))
            print(f"\nscreenshot of the first screen: {shot}")
            data = pg.evaluate("""() => ({
                images: Array.from(document.images).map(i => [i.getAttribute('src'),
                                                                i.naturalWidth, i.naturalHeight]),
                headings: Array.from(document.querySelectorAll('h1,h2,h3')).map(
                    h => [h.tagName, h.textContent.trim()]),
                tables: document.querySelectorAll('table').length,
                rows: Array.from(document.querySelectorAll('table')).map(
                    t => t.querySelectorAll('tr').length),
                links: Array.from(document.querySelectorAll('a[href]')).map(a => a.href),
                width: document.documentElement.scrollWidth,
                viewport: window.innerWidth})""")
        finally:
            ctx.close()
    data["screenshot"] = shot
    return data, log


def test_every_image_loads(page, report):
    data, log = page
    md = report[1].read_text()
    want = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", md)
    assert [src for src, _, _ in data["images"]] == want
    assert want, "the report has no figures"
    bad = [(src, w, h) for src, w, h in data["images"] if not (w > 0 and h > 0)]
    assert not bad, bad
    assert not log["failed"], log["failed"]
    assert any(src.endswith("seed000_fig2_diagram.svg") for src in want)


def test_no_console_error(page):
    _, log = page
    assert not log["errors"], log["errors"]
    assert not [m for m in log["console"] if m[0] in ("error", "warning")], log["console"]


def test_headings_and_tables_are_there(page, report):
    data, _ = page
    md = report[1].read_text().splitlines()
    want = [(f"H{len(ln) - len(ln.lstrip('#'))}", ln.lstrip("#").strip()) for ln in md
            if re.match(r"#{1,3} ", ln)]
    got = [(tag, text) for tag, text in data["headings"]]
    strip = lambda s: re.sub(r"[`*]", "", s)  # noqa: E731 - Markdown emphasis is not text
    assert [(t, strip(x)) for t, x in got] == [(t, strip(x)) for t, x in want]
    n_tables = sum(1 for i, ln in enumerate(md) if ln.startswith("|")
                   and (i == 0 or not md[i - 1].startswith("|")))
    assert data["tables"] == n_tables and n_tables > 5
    assert all(r >= 2 for r in data["rows"])          # a header and at least one row


def test_local_links_resolve_and_no_horizontal_scroll(page):
    data, _ = page
    missing = []
    for href in data["links"]:
        u = urlparse(href)
        if u.scheme == "file" and not Path(unquote(u.path)).exists():
            missing.append(href)
    assert not missing, missing
    assert data["width"] <= data["viewport"], "the page scrolls sideways"
    assert data["screenshot"].stat().st_size > 10_000
