"""Layer 5, analysis: run outputs to tables: reading, distributions, Br/Bp/eta, fits,
breakage.csv and fits.json, calibration fits, the field comparison (docs/architecture.md).
"""
