"""Where the package's outputs lie by default: constants only, so that the command line can name them
in its help without importing the modules that write them."""

from __future__ import annotations

from pathlib import Path

__all__ = ["ANIMATION_PATH", "SITE_DIR"]

ANIMATION_PATH = Path("figures/reaching.gif")
"""The animation of the trained arms (``replicate animate``, :mod:`replication.publish.animation`)."""

SITE_DIR = Path("results/site")
"""The docs site (``replicate report``, :mod:`replication.publish.site`)."""
