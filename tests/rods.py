"""The SI rods the tests write into rod, study and problem files (TOML text).

Tests edit these texts by replacing whole lines (``"rho = 7850.0"`` and so on), so
the lines are kept exactly as written here.
"""

import tomllib

#: The default study's rod: 0.5 m steel, 20 mm x 4 mm section, 5 mm crank, 157 g slider.
DEFAULT_ROD_TOML = ("L = 0.5\nr = 0.005\nE = 210e9\nI = 1.0666666666666667e-10\nA = 8.0e-5\nrho = 7850.0\n"
                    "m_slider = 0.157\nmu_c = 3.56e7\n")

#: The rod of examples/band_design.toml: 0.25 m, the same section, 12.5 mm crank, 78.5 g slider.
SMALL_ROD_TOML = ("L = 0.25\nr = 0.0125\nE = 210e9\nI = 1.0666666666666667e-10\nA = 8.0e-5\nrho = 7850.0\n"
                  "m_slider = 0.0785\nmu_c = 8.9e6\n")

#: The same as keyword arguments of ``Design.from_physical``.
SMALL_ROD = tomllib.loads(SMALL_ROD_TOML)
