"""Metrics, stability and observer-pole analyses, limit cycles, identification and plots."""
