"""Pressure solvers, registered by name: "dfsph" [BK15], "iisph" [II14], "wcsph" [BT07]."""
from . import dfsph_bender2015, iisph_ihmsen2014, wcsph_becker2007  # noqa: F401  (register the solvers)
