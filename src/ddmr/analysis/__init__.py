"""Analysis of results: metrics, figures, animations and report pages."""
