"""Ground for the bodies: a flat plane or paper 002's uneven terrain as a heightfield.

Paper 002 (Table 2.3, Fig. 2.4): an 8 m long, 6 m wide object with 0.6 cm "peaks",
friction 0.9, and a flat area where the walker starts. We generate it as a MuJoCo
``hfield``: smooth random bumps (white noise low-pass filtered with a Gaussian of
``BUMP_SIGMA``, rescaled to [0, 1]) times ``PEAK_HEIGHT``, multiplied by a mask that is 0
over the start area and ramps to 1 over ``RAMP`` metres. The field spans
x in [-1, 7] m (walking direction +x, the body starts at x = 0) and y in [-3, 3] m; the
start area is x < ``START_FLAT_UNTIL``. Around the field a plane 1 mm below its base level
(``ground_outside``) catches a walker that falls or walks off it; contacts with it are not
part of the GRF sensors, so tasks should end episodes before the walker leaves the field.

Both terrains name their collision geom ``floor`` (the GRF sensors reference it), with
``contype=0, conaffinity=1`` so it collides with the foot spheres (``contype=1``) only.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

FLOOR_NAME = "floor"
FLAT_FRICTION = 0.8  # MuJoCo uses the max of the two geoms' friction: 0.8 with the feet
UNEVEN_FRICTION = 0.9
LENGTH, WIDTH = 8.0, 6.0
X_START = -1.0
PEAK_HEIGHT = 0.006
GRID = 0.04
BUMP_SIGMA = 0.06
START_FLAT_UNTIL = 1.0
RAMP = 0.5
BASE_DEPTH = 0.5  # solid block below the surface: a falling body must not tunnel through
SEED = 2019
HFIELD_FILE = "terrain/uneven_hfield.bin"
TERRAINS = ("flat", "uneven")


def uneven_heights(seed: int = SEED) -> np.ndarray:
    """Normalised [0, 1] elevation grid, shape (nrow, ncol) = (y samples, x samples).

    Row 0 is the -y edge, column 0 the -x edge (MuJoCo's hfield layout).
    """
    nx = int(round(LENGTH / GRID)) + 1
    ny = int(round(WIDTH / GRID)) + 1
    rng = np.random.default_rng(seed)
    noise = rng.standard_normal((ny, nx))
    ky = np.fft.fftfreq(ny, d=GRID)[:, None]
    kx = np.fft.rfftfreq(nx, d=GRID)[None, :]
    kernel = np.exp(-2 * (np.pi * BUMP_SIGMA) ** 2 * (kx**2 + ky**2))
    smooth = np.fft.irfft2(np.fft.rfft2(noise) * kernel, s=(ny, nx))
    smooth = (smooth - smooth.min()) / (smooth.max() - smooth.min())
    x = X_START + np.arange(nx) * GRID
    mask = np.clip((x - START_FLAT_UNTIL) / RAMP, 0.0, 1.0)[None, :]
    h = smooth * mask
    return h / h.max()


def write_hfield(path: Path, heights: np.ndarray) -> None:
    """MuJoCo's custom hfield binary: int32 nrow, int32 ncol, then float32 row-major data."""
    path.parent.mkdir(parents=True, exist_ok=True)
    nrow, ncol = heights.shape
    with open(path, "wb") as f:
        f.write(np.array([nrow, ncol], dtype=np.int32).tobytes())
        f.write(heights.astype(np.float32).tobytes())


def hfield_bytes(seed: int = SEED) -> bytes:
    h = uneven_heights(seed)
    return np.array(h.shape, dtype=np.int32).tobytes() + h.astype(np.float32).tobytes()


def add_terrain(asset: ET.Element, worldbody: ET.Element, kind: str) -> None:
    """Append the terrain's assets and its ``floor`` geom to an MJCF tree."""
    if kind not in TERRAINS:
        raise ValueError(f"unknown terrain {kind!r}; choose one of {TERRAINS}")
    ET.SubElement(asset, "texture", name="grid", type="2d", builtin="checker", width="512",
                  height="512", rgb1="0.55 0.6 0.65", rgb2="0.45 0.5 0.55")
    ET.SubElement(asset, "material", name="grid", texture="grid", texrepeat="8 8",
                  reflectance="0.1")
    common = {"name": FLOOR_NAME, "contype": "0", "conaffinity": "1", "condim": "3",
              "material": "grid", "group": "0"}
    if kind == "flat":
        ET.SubElement(worldbody, "geom", type="plane", size="50 50 0.1",
                      friction=f"{FLAT_FRICTION} 0.005 0.0001", **common)
        return
    ET.SubElement(asset, "hfield", name="uneven", file=HFIELD_FILE,
                  size=f"{LENGTH / 2:g} {WIDTH / 2:g} {PEAK_HEIGHT:g} {BASE_DEPTH:g}")
    ET.SubElement(worldbody, "geom", type="hfield", hfield="uneven",
                  pos=f"{X_START + LENGTH / 2:g} 0 0",
                  friction=f"{UNEVEN_FRICTION} 0.005 0.0001", **common)
    outside = dict(common, name="ground_outside")
    ET.SubElement(worldbody, "geom", type="plane", size="50 50 0.1", pos="0 0 -0.001",
                  friction=f"{FLAT_FRICTION} 0.005 0.0001", **outside)


def model_assets(kind: str) -> dict[str, bytes]:
    """In-memory assets needed to compile a terrain from an XML string."""
    return {HFIELD_FILE: hfield_bytes()} if kind == "uneven" else {}
