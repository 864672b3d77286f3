"""Debian's chromium, headless, as the pictures of the page and of a replay are taken
(software WebGL; without the background-networking flags chromium keeps trying hosts
this machine cannot reach)."""

from __future__ import annotations

from typing import Any

CHROMIUM_FLAGS = [
    "--no-sandbox", "--disable-gpu", "--use-gl=swiftshader", "--enable-unsafe-swiftshader",
    "--disable-background-networking", "--disable-component-update", "--disable-sync",
    "--no-first-run",
]
VIEWPORT: Any = {"width": 1400, "height": 900}  # playwright's ViewportSize
PAGE_TIMEOUT_MS = 60_000
