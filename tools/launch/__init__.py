"""The `nad run` launch: the system's processes, their launch, supervision and stop, run plan, session and report."""
