"""Geometry and meshes: what is meshed, where it sits, and how cohesive elements go in.

:mod:`~sandrepro.geometry.particles` meshes the elliptical and circular sand particles
and lays them in a row on the rail; :mod:`~sandrepro.geometry.rail` meshes the graded
rail; both drive gmsh through :mod:`~sandrepro.geometry.gmsh_session`.
:mod:`~sandrepro.geometry.cohesive_insertion` splits a particle mesh so that every
triangle owns its nodes and puts a zero-thickness cohesive element on every interior edge;
:mod:`~sandrepro.geometry.triangle_mesh` holds what every triangle mesh shares
(orientation, counts); :mod:`~sandrepro.geometry.case_layout` builds the meshes of a
configured paper case from the config and holds the paper's Table 3 element counts.
Lengths are in mm; the rail top is y = 0 and the wheel starts at x = 0.
"""
