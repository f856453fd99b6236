"""Sensor models and state estimators of a semi-active suspension ECU (issue 19)."""
