"""Helpers for tests in a real browser: a meshcat server and headless Chromium, both
stopped on exit, every wait bounded, and a pixel count of the leg-zone colours."""

from __future__ import annotations

import contextlib
import io

import numpy as np
import pytest
from PIL import Image

from stewart_apc.viewer import HeadlessChromium, ViewerServer, chromium_paths

SERVER_TIMEOUT = 20.0
BROWSER_TIMEOUT = 40.0


@contextlib.contextmanager
def running_server():
    with ViewerServer(timeout=SERVER_TIMEOUT) as server:
        yield server


@contextlib.contextmanager
def running_chromium():
    """Headless Chromium; the test skips, naming the fix, only if it is not installed."""
    if chromium_paths() is None:
        pytest.skip(
            "Chromium is not installed: run 'make browser' "
            "(apt-get install chromium chromium-driver)"
        )
    with HeadlessChromium(size=(1024, 700), timeout=BROWSER_TIMEOUT) as browser:
        yield browser


def zone_pixels(png: bytes) -> dict[str, int]:
    """Pixels of a screenshot that show the red and the green of the leg zones (by hue, so
    shading does not matter; the orange redundant leg and the amber zone count as neither)."""
    rgb = np.asarray(Image.open(io.BytesIO(png)).convert("RGB"), dtype=float)
    r, g, b = rgb[..., 0], rgb[..., 1], rgb[..., 2]
    red = (r > 90) & (g < 0.3 * r) & (b < 0.3 * r)
    green = (g > 80) & (r < 0.6 * g) & (b < 0.6 * g)
    return {"red": int(red.sum()), "green": int(green.sum())}
