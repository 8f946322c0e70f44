"""Repeated-measures and mixed ANOVA, descriptives, post hoc tests and planned contrasts."""
