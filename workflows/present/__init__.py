"""Layer 6, present: tables to figures and reports; the one place that sets matplotlib's Agg
backend and saves figures (docs/architecture.md).
"""
