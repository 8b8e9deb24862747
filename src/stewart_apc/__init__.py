"""Active preload control of a redundantly actuated Stewart platform.

The public entry points are the platform description (:func:`load_platform`), the
kinematics (:mod:`stewart_apc.model.kinematics`) and the dynamics models that all answer one
question, the affine leg-force model ``f = a + B f_r`` (:mod:`stewart_apc.dynamics`).
"""

from stewart_apc.errors import InputError
from stewart_apc.model.description import Platform, load_platform

__all__ = ["InputError", "Platform", "load_platform"]
__version__ = "0.1.0"
