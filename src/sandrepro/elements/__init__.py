"""Element kernels: the per-element physics that the explicit solver loops over.

:mod:`~sandrepro.elements.triangle` holds the CPE3 bulk triangle (corotational linear
elastic, with Abaqus-style bulk viscosity): reference geometry, lumped masses, stable
increments, the per-step force kernels and the stress output.
:mod:`~sandrepro.elements.cohesive` holds the zero-thickness four-node cohesive element
(COH2D4): its kinematics, nodal forces, damage update, deletion and stable increment; the
traction-separation law it integrates lives in :mod:`sandrepro.materials`. Every kernel is
an ``@numba.njit`` loop over flat arrays in mm, N, MPa, t, s and mJ; none allocates per
step.
"""
