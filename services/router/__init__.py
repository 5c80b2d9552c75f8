"""A Zenoh router for local runs (across machines, the official zenohd plays this role)."""
