"""The weakly compressible SPH engine (methods.md §1-9, §12): Numba kernels on plain arrays
plus the Python objects that orchestrate them.  Scene-agnostic: 2D (x-z) and 3D (x-y-z).

Coordinate convention: positions are arrays of shape (n, d); the last column is always the
vertical z (gravity acts along it).  In 2D the columns are (x, z); in 3D (x, y, z).
"""
