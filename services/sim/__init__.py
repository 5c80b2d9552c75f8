"""The simulator as a bus service (the world itself is the pure package ``sim``)."""
