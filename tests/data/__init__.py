"""Test platforms with more than one redundant leg, hand-placed on the paper's hexapod.

``two-upper.toml``: a mirrored pair above the platform (m = 2); ``two-upper-one-inner.toml``:
that pair and the paper's inner leg (m = 3). :data:`PLATFORMS` lists them after the presets,
as :func:`~stewart_apc.model.platform_files.load_platform` takes them, and :func:`spec_id`
names each in a test id.
"""

from pathlib import Path

DATA = Path(__file__).parent
TWO_UPPER = str(DATA / "two-upper.toml")
THREE_LEGS = str(DATA / "two-upper-one-inner.toml")
PRESETS = ("paper-upper", "paper-inner")
PLATFORMS = (*PRESETS, TWO_UPPER, THREE_LEGS)


def spec_id(spec: str) -> str:
    """``paper-upper`` for a preset, ``two-upper`` for ``tests/data/two-upper.toml``."""
    return Path(spec).stem
