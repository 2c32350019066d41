"""Figures, one module per family; the only place matplotlib is imported."""
