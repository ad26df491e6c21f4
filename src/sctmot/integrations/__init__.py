"""Interop with the libraries tracking users already hold: :mod:`sctmot.integrations.supervision`."""
