"""surfsph: a batch pipeline for surf-zone studies with weakly compressible SPH.

Reproduces the GPUSPH study of wave-induced mean flows over the Drønen et al. (2002)
bar / rip-channel bathymetry (Jalali Farahani, Dalrymple, Hérault & Bilotta).
"""

__version__ = "0.1.0"
