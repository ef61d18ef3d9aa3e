"""Reporting: the HTML report and where a comparison fails (time windows, operating regimes)."""
