"""Generators for the MuJoCo assets in ``assets/models/`` (run ``python -m loco.assets_build``).

- :mod:`~loco.assets_build.osim`: read OpenSim ``.osim`` files;
- :mod:`~loco.assets_build.moment_arms`: OpenSim path geometry (reference lengths/moment arms);
- :mod:`~loco.assets_build.muscles`: Thelen -> MuJoCo muscle parameter mapping;
- :mod:`~loco.assets_build.osim_to_mjcf`: MJCF writer for the three bodies;
- :mod:`~loco.assets_build.terrain`: flat plane and uneven heightfield.
"""
