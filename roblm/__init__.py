"""roblm: GPT-2 as a grounded robot task planner on ALFRED, with a symbolic simulator and a Fast Downward baseline."""
__version__ = "0.1.0"
