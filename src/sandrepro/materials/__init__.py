"""Material laws: the constitutive relations the element kernels evaluate point by point.

:mod:`~sandrepro.materials.traction_separation` is the bilinear mixed-mode cohesive law
of the paper (quadratic nominal-stress onset, Benzeggagh-Kenane fracture energy, linear
softening, irreversible damage): its parameters (Table 2), the ``traction`` function that
:mod:`sandrepro.elements.cohesive` inlines, and the closed-form openings, damage and
energy densities that the verification cases and Fig. 2 use. The bulk material is linear
elastic and is written into the triangle kernel (:mod:`sandrepro.elements.triangle`).
Units: mm, MPa, N/mm^3, N/mm.
"""
