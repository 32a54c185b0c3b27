"""Figures and rendered reports (matplotlib, Agg backend)."""
