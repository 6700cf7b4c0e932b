"""Simulation: interface, symbolic backend, navigation, grounding, goals, THOR and its stand-in."""
