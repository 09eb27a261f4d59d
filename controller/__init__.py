"""Identification and controller design (plain numpy/scipy/python-control; no FMI imports)."""
