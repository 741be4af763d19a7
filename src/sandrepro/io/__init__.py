"""Files in and out: atomic writes (:mod:`~sandrepro.io.atomic`), provenance (commit and config
hash, :mod:`~sandrepro.io.provenance`), the per-case run files and their history-variable
registry (:mod:`~sandrepro.io.run_files`), checkpoints (:mod:`~sandrepro.io.checkpoint`) and mesh
files (VTU, Abaqus ``.inp``: :mod:`~sandrepro.io.mesh_files`). Every writer here goes through
:func:`sandrepro.io.atomic.atomic_path`."""
