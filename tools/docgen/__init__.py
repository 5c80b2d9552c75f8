"""The generated parts of the docs: the bus tables and the dataflow picture."""
