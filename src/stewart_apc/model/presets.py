"""The preset platforms: ``urdf/<name>.toml``, beside the URDF and MJCF generated from them.

Listing them reads only the folder, so a command's ``--help`` can name them without
loading the description layer.
"""

from pathlib import Path

URDF_DIR = Path(__file__).resolve().parents[3] / "urdf"


def available_presets() -> list[str]:
    return sorted(p.stem for p in URDF_DIR.glob("*.toml"))
