"""A text environment over roblm's simulator: ALFRED episodes played step by step (Gymnasium API)."""
