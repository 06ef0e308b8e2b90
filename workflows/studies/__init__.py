"""Layer 7, studies: plan points, run them through the sweep layer, hand the tables to
``present`` (the main study, calibration, field validation, accuracy, stability, the
contact-law check; docs/architecture.md).
"""
