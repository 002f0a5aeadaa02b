#!/usr/bin/env python3
"""Plot S(k, omega) of a fluctus <name>_structure_factor.h5 file (a run with
structure_factor.dynamic_modes) against the windowed exact discrete theory and
the continuum Landau-Placzek spectrum, and write an image.

    python/scripts/plot_dynamic_structure_factor.py FILE --pair rho,rho -o skw.png

Runs from the source tree as it is, or installed as `fluctus-plot-dynamic-structure-factor`.
"""
import os
import sys

try:
    import fluctus.structure_factor
except ImportError:
    sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
    import fluctus.structure_factor

if __name__ == "__main__":
    sys.exit(fluctus.structure_factor.main_dynamic())
