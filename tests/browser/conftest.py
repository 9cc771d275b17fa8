"""Fixtures of the real-browser tests: headless Chromium driven by Playwright, and a guarded page loader.

The browser is Debian's ``chromium`` (``/usr/bin/chromium``, or
``$KNITCAD_CHROMIUM``), launched by Playwright with software WebGL
(SwiftShader), no sandbox (CI runs as root) and none of Chromium's own
background traffic. Every test here is skipped, with the reason, where
Playwright or the browser is missing; CI installs both (``.ci/run``).

Every page is opened through :func:`open_page`, which routes every request:
the page's own file is let through, anything else is refused and recorded,
and the test fails on it (a page must fetch nothing).
"""

from __future__ import annotations

import os
import shutil
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pytest

from knitcad.io.viewer import HEADLESS_CHROMIUM_ARGS

#: Chromium's flags: headless software WebGL, and no network of its own (the
#: closed network refuses the connections its background services try).
CHROMIUM_ARGS = list(HEADLESS_CHROMIUM_ARGS)
#: The viewport of every page: the size the docs' screenshot has.
VIEWPORT = {"width": 1280, "height": 800}
#: Seconds a page may take to draw (software WebGL on a loaded 2-core machine).
READY_TIMEOUT = 120.0


def chromium_path() -> str | None:
    """The Chromium executable the tests drive, or None."""
    env = os.environ.get("KNITCAD_CHROMIUM")
    if env:
        return env if Path(env).is_file() else None
    for name in ("chromium", "chromium-browser"):
        found = shutil.which(name)
        if found:
            return found
    return None


@pytest.fixture(scope="session")
def browser() -> Iterator[Any]:
    """One headless Chromium for the session (skipped, with the reason, where it cannot start)."""
    sync_api = pytest.importorskip("playwright.sync_api", reason="Playwright is not installed (pip install playwright)")
    exe = chromium_path()
    if exe is None:
        pytest.skip("no Chromium: apt-get install chromium (or set KNITCAD_CHROMIUM)")
    with sync_api.sync_playwright() as pw:
        try:
            b = pw.chromium.launch(executable_path=exe, args=CHROMIUM_ARGS, headless=True)
        except Exception as exc:  # noqa: BLE001 - any launch failure is a reason to skip, stated
            pytest.skip(f"Chromium at {exe} does not start under Playwright: {exc}")
        yield b
        b.close()


@dataclass
class OpenPage:
    """A loaded page and what it did."""

    page: Any
    url: str
    console: list[tuple[str, str]] = field(default_factory=list)
    refused: list[str] = field(default_factory=list)

    @property
    def errors(self) -> list[str]:
        """Console errors and uncaught exceptions."""
        return [text for kind, text in self.console if kind in ("error", "pageerror")]

    def hook(self, expr: str = "window.knitcad") -> Any:
        """Evaluate a JavaScript expression (by default the page's hook) and return its value."""
        return self.page.evaluate(f"() => {expr}")

    def assert_clean(self) -> None:
        """No request beyond the page itself, no console error."""
        assert not self.refused, f"the page tried to fetch: {self.refused}"
        assert not self.errors, f"console errors: {self.errors}"


@pytest.fixture
def open_page(browser: Any) -> Iterator[Callable[..., OpenPage]]:
    """``open_page(path, wait=True)``: load ``path`` from file:// with every request guarded.

    With ``wait``, returns once the page's hook says it has drawn
    (``window.knitcad.ready``), failing on a reported error.
    """
    contexts = []

    def opener(path: Path, wait: bool = True) -> OpenPage:
        ctx = browser.new_context(viewport=VIEWPORT, device_scale_factor=1)
        contexts.append(ctx)
        page = ctx.new_page()
        url = Path(path).resolve().as_uri()
        opened = OpenPage(page, url)
        page.on("console", lambda m: opened.console.append((m.type, m.text)))
        page.on("pageerror", lambda e: opened.console.append(("pageerror", str(e))))

        def guard(route: Any) -> None:
            if route.request.url == url:
                route.continue_()
            else:
                opened.refused.append(route.request.url)
                route.abort()

        ctx.route("**/*", guard)
        page.goto(url)
        if wait:
            page.wait_for_function(
                "() => window.knitcad && (window.knitcad.ready || window.knitcad.errors.length)",
                timeout=1000 * READY_TIMEOUT,
            )
            errors = opened.hook("window.knitcad.errors")
            assert not errors, f"the page reported: {errors}"
        return opened

    yield opener
    for ctx in contexts:
        ctx.close()
