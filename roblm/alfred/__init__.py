"""ALFRED input: trajectories, object types, the agent's camera, scenes, the fetcher."""
