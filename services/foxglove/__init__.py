"""Foxglove's own message types derived from the bus, for recordings and the live view."""
