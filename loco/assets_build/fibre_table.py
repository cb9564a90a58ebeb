"""The OpenSim muscle parameters osim-rl normalises its fibre observations by, as a table.

osim-rl's ``L2M2019Env`` reports fibre force / max isometric force, fibre length / optimal
fibre length and fibre velocity / optimal fibre length (``osim/env/osim.py``,
``get_observation_dict``). `loco.envs.fibre` computes those from the MuJoCo muscle state and
needs, per muscle, Fmax, l_opt, the tendon slack length and the pennation angle at optimal
length: this writes them from the OpenSim model to
``assets/models/reference/l2m2019_fibres.json`` (provenance in the file).
"""

from __future__ import annotations

from pathlib import Path

from loco.assets_build.osim import load_osim


def fibre_table(osim_path: str | Path) -> dict:
    """{"source", "units", "muscles": {name: {fmax, l_opt, l_slack, pennation}}}."""
    osim = load_osim(osim_path)
    return {
        "source": f"{Path(osim_path).name} (PyPI sdist osim-rl 3.0.11, osim/models/, "
                  "Apache-2.0), read by loco.assets_build.fibre_table",
        "units": {"fmax": "N", "l_opt": "m", "l_slack": "m", "pennation": "rad"},
        "muscles": {
            name: {"fmax": m.fmax, "l_opt": m.l_opt, "l_slack": m.l_slack,
                   "pennation": m.pennation}
            for name, m in osim.muscles.items()
        },
    }
