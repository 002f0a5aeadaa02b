#!/usr/bin/env python3
"""Plot the velocity autocorrelation C(t)/C(0) of a fluctus <name>_correlator.h5
file on log-log axes with the theories of a Brownian bead (or piston) in a gas
overlaid: C(0) = k_BT/M, the k_BT/(M + M_f/2) plateau, the k_BT/(12ρ(πνt)^{3/2})
tail (and its periodic-box mode sum), Epstein's free-molecular exp(−γt/M).

    python/scripts/plot_vacf.py out/bead/bead_correlator.h5 --mass 50 --radius 2 -o vacf.png
    python/scripts/plot_vacf.py FILE --series "bead0.vx,bead0.vy,bead0.vz" --integral

k_BT, ρ, m, ν (dilute hard spheres) and a cubic box come from the deck stored
in the file; M, a (or a piston's area A) from the series' attributes mass,
radius, area when a component wrote them, else from the options (which
override everything). Runs from the source tree as it is (it finds
../fluctus), or with the package installed (`pip install ./python`, also as
`fluctus-plot-vacf`).
"""
import os
import sys

try:
    import fluctus.vacf
except ImportError:
    sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
    import fluctus.vacf

if __name__ == "__main__":
    sys.exit(fluctus.vacf.main())
