"""The explicit solver: what to solve (:mod:`.model`), its prepared flat-array form with the
stable increment, state and energies (:mod:`.solver`, :mod:`.state`), the one compiled step
loop every run goes through (:mod:`.integrator`, with the smooth-step ramps of
:mod:`.amplitude`), the rigid wheel and contact steps that loop calls for the wheel-rail
model (:mod:`.wheel_contact`), and what a run records (:mod:`.history`: time histories,
snapshots, netCDF and VTU files).
"""
