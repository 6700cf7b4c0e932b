"""Fast Downward: PDDL problems, the solver, the independent validator."""
