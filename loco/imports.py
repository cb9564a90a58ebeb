"""Resolve `package.module:attribute` strings from configs (configs name code, hold none)."""

from __future__ import annotations

import importlib
from typing import Any


def import_object(path: str) -> Any:
    """Import `pkg.mod:attr` (or `pkg.mod` for a module) with an error naming the bad part."""
    module_name, _, attr = path.partition(":")
    try:
        module = importlib.import_module(module_name)
    except ModuleNotFoundError as err:
        raise ImportError(
            f"cannot import module {module_name!r} named in config ({path!r}): {err}"
        ) from err
    if not attr:
        return module
    try:
        return getattr(module, attr)
    except AttributeError:
        raise ImportError(
            f"module {module_name!r} has no {attr!r} (named in config as {path!r})"
        ) from None
