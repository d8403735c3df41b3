"""The bench's cache: where built and unpacked FMUs and the ground-computed regulator gains are kept
(HIL_CACHE_DIR, or the user's cache directory)."""

from __future__ import annotations

import os
from pathlib import Path

import platformdirs

CACHE_DIR = "HIL_CACHE_DIR"  # environment variable: where the cache is


def cache_dir() -> Path:
    return Path(os.environ.get(CACHE_DIR) or platformdirs.user_cache_path("spacecraft-hil"))
