"""The ridecomfort application: CLI verbs, report, graph runner, over the library packages."""
