#!/usr/bin/env python3
"""Plot S(k) of a fluctus <name>_structure_factor.h5 file against the continuum
value and the exact discrete theory of every mode, and write an image.

    python/scripts/plot_structure_factor.py out/structure_factor_1d/structure_factor_1d_structure_factor.h5 \
        --pair rho,rho --pair T,T -o sk.png            # per mode against |k|
    python/scripts/plot_structure_factor.py FILE --shells --ratio -o sk.png   # |k| shells / continuum
    python/scripts/plot_structure_factor.py FILE --summary                    # z statistics per pair

Runs from the source tree as it is (it finds ../fluctus), or with the package
installed (`pip install ./python`, also as `fluctus-plot-structure-factor`).
"""
import os
import sys

try:
    import fluctus.structure_factor
except ImportError:
    sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
    import fluctus.structure_factor

if __name__ == "__main__":
    sys.exit(fluctus.structure_factor.main())
