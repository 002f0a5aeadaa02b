#!/usr/bin/env python3
"""Plot observables of a fluctus diagnostics file against time and write an image.

    python/scripts/plot_series.py out/noise_probe/noise_probe_diagnostics.h5 \
        --column noise_probe.variance --reference noise_probe.variance=1/7 -o variance.png

Runs from the source tree as it is (it finds ../fluctus), or with the package
installed (`pip install ./python`, which also installs it as `fluctus-plot-series`).
Needs no display: figures are drawn with matplotlib's Agg renderer.
"""
import os
import sys

try:
    import fluctus.plot
except ImportError:
    sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
    import fluctus.plot

if __name__ == "__main__":
    sys.exit(fluctus.plot.main())
