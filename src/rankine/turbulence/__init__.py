"""Turbulence models (vorticityMethod), each a non-pressure stage of the step skeleton:

  "rankine"                 Wang et al. 2020 (the paper this project implements)  rankine_wang2020.py
  "micropolar"              Bender et al. 2017 (MPSPH)                           micropolar_bender2017.py
  "vorticity_confinement"   Fedkiw et al. 2001 / Macklin & Mueller 2013          vorticity_confinement.py
  "vorticity_refinement"    Liu et al. 2021 (stream function)                    vorticity_refinement_liu2021.py

Each is a ``rankine.sim.stage.TurbulenceModel`` (the stage contract: ``name``, ``writes``,
``vorticity_field``, ``declare``, ``apply``, and ``energy(dt)``, the kinetic energy it added this
step) and registers itself by name (``registry.register("turbulence", name)``) with a classmethod
``from_material(material, spacing)`` that builds it from the material's parameter block. A new model
is one new file, imported here.
"""
from . import micropolar_bender2017, rankine_wang2020, vorticity_confinement, vorticity_refinement_liu2021  # noqa: F401,E402
