"""Problem sets, runs of scenes, sweeps and metrics."""
