"""A real headless browser on a report page (Playwright driving Debian's Chromium, no browser download):
what it asked for beyond the file, what it said on its console, which images it could not decode, its
text, and a screenshot."""

from __future__ import annotations

import os
import shutil
from dataclasses import dataclass, field
from pathlib import Path

import pytest

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
# as the machine notes advise: no background networking, no component updates, no GPU, no sandbox (root)
FLAGS = ["--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run", "--disable-background-networking",
         "--disable-component-update", "--disable-sync"]


@dataclass
class Loaded:
    text: str
    outside: list[str] = field(default_factory=list)  # requests for anything but the page's own file
    console: list[str] = field(default_factory=list)  # console errors and page errors
    undecoded: list[str] = field(default_factory=list)  # images that did not decode
    images: int = 0
    cells: dict[str, list[list[str]]] = field(default_factory=dict)  # by row selector: each row's cell texts


def open_report(path: Path, screenshot: Path | None = None, rows: tuple[str, ...] = ()) -> Loaded:
    """Load `path` from file:// in headless Chromium at 1280 px; every request but the file itself is
    refused and recorded. `rows`: CSS selectors of table rows whose cells are read back."""
    if CHROMIUM is None:
        if os.environ.get("HIL_REQUIRE_BROWSER"):
            pytest.fail("no chromium, and HIL_REQUIRE_BROWSER is set (.ci/run installs Debian's chromium)")
        pytest.skip("no chromium (apt install chromium; .ci/run installs it)")
    from playwright.sync_api import sync_playwright

    url = path.resolve().as_uri()
    loaded = Loaded("")
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=FLAGS)
        page = browser.new_page(viewport={"width": 1280, "height": 900})
        page.on("console", lambda m: loaded.console.append(m.text) if m.type == "error" else None)
        page.on("pageerror", lambda e: loaded.console.append(str(e)))

        def route(r):
            if r.request.url == url:
                return r.continue_()
            if not r.request.url.startswith("data:"):
                loaded.outside.append(r.request.url)
            return r.abort() if not r.request.url.startswith("data:") else r.continue_()

        page.route("**/*", route)
        page.goto(url, wait_until="load")
        loaded.images = page.eval_on_selector_all("img", "imgs => imgs.length")
        loaded.undecoded = page.eval_on_selector_all(
            "img", "imgs => imgs.filter(i => !(i.complete && i.naturalWidth > 0)).map(i => i.alt)")
        loaded.text = page.inner_text("body")
        for selector in rows:
            loaded.cells[selector] = page.eval_on_selector_all(
                selector, "rows => rows.map(r => Array.from(r.cells).map(c => c.innerText))")
        if screenshot is not None:
            page.screenshot(path=str(screenshot), full_page=True)
        browser.close()
    return loaded
