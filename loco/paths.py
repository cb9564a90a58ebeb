"""Where `conf/` and `assets/` live, for a repository checkout and for a plain `pip install .`.

In a checkout (or editable install) they sit next to the `loco/` package; a non-editable
install ships them inside the package as `loco/_conf` and `loco/_assets` (see pyproject).
"""

from __future__ import annotations

from pathlib import Path

_PKG = Path(__file__).resolve().parent


def _first_existing(candidates: list[Path], marker: str, what: str) -> Path:
    for path in candidates:
        if (path / marker).exists():
            return path
    tried = ", ".join(str(p) for p in candidates)
    raise FileNotFoundError(
        f"loco cannot find its {what} (looked in {tried}). Reinstall with `pip install .` "
        "from the repository root, or run from a checkout."
    )


def conf_dir() -> Path:
    """Directory holding `config.yaml` and the Hydra config groups."""
    return _first_existing([_PKG.parent / "conf", _PKG / "_conf"], "config.yaml", "configs")


def assets_dir() -> Path:
    """Directory holding MJCF models and reference data."""
    return _first_existing([_PKG.parent / "assets", _PKG / "_assets"], "README.md", "assets")
