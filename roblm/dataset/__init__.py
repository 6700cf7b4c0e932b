"""The RobLM dataset: plan format, Graph2NL, prepare, the prepared-data interface."""
