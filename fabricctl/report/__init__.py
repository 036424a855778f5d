"""Reports: the JSON run document, trajectories, terminal tables and figures."""
