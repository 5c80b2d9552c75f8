"""The `nad` subcommands of the bus tools: status, echo, hz, keys, goal, record, replay, router, plot."""
