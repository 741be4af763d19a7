"""sandrepro: open reproduction of rail sand crushing in the wheel-rail contact (2D explicit FE).

Units throughout: mm, N, MPa, tonne, s; energies in mJ (N mm).
"""

__version__ = "0.1.0"
