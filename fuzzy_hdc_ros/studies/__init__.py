"""Numerical studies (``python -m fuzzy_hdc_ros.studies.<name>``)."""
