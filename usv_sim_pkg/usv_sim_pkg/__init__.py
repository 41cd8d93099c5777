"""Plant simulator, fault injector, MCAP recorder and bag player."""
