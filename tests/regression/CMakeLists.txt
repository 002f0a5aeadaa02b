# Physics observables against theory, with statistical error bars.
