"""Replication of ATRTD3 (Hou et al., Actuators 2021, 10(10), 254)."""

__version__ = "0.1.0"
