"""Force-conditioned image synthesis (thesis Chapter 5): images and vessel masks at probe forces that were not
imaged, from a location's 2 N / 10 N pair.

- :mod:`usflow.synthesis.location`: what a generator starts from (:class:`ForcePair`) and what it returns
  (:class:`Synthesis`), and masks warped with their images.
- :mod:`usflow.synthesis.constant_stiffness`: K_const, the registrar's flow scaled linearly with force (Eq 5.1).
- :mod:`usflow.synthesis.variable_stiffness`: K_var, Phy-UGen rolled out over a grid of forces.
- :mod:`usflow.synthesis.nearest_frame`: the trivial row, the 10 N frame itself at every force.
"""

from usflow.synthesis.constant_stiffness import ConstantStiffness, scale_flow
from usflow.synthesis.location import ForcePair, Synthesis, warp_mask
from usflow.synthesis.nearest_frame import NearestRealFrame
from usflow.synthesis.variable_stiffness import VariableStiffness, force_grid

__all__ = ["ForcePair", "Synthesis", "warp_mask", "ConstantStiffness", "scale_flow", "NearestRealFrame", "VariableStiffness",
           "force_grid"]
