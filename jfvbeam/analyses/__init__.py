"""Analyses: nonlinear and linear static, linear buckling."""
