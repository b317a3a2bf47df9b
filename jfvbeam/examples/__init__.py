"""Ready-made models and scenarios."""
