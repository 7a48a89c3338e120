"""The teaching Space's scale-free soft contacts (Box2D v3's soft step as an explicit spring-dashpot).

* :mod:`jamkit.soft.rule` -- the rule: contact frequency from the scene, stiffness and damping from the
  pair's mass and materials, substeps (:class:`SoftContact`, the Space's default contact strategy);
* :mod:`jamkit.soft.kernel` -- the compiled forces and substep loop over candidate lists;
* :mod:`jamkit.soft.reference` -- the NumPy reference over every pair;
* :mod:`jamkit.soft.engine` -- one ``Space.step``: candidate lists, substeps, contact records.
"""

from .rule import SoftContact, damping_ratio_for_elasticity, elasticity_of_damping_ratio

__all__ = ["SoftContact", "damping_ratio_for_elasticity", "elasticity_of_damping_ratio"]
