"""Answers of any form read onto the plan grammar, for every planner whose plans come from outside (`llm`, `file`,
a user's class): `reader` (the structure), `sentences` (one step as a sentence), `names` (names to scene types)."""
from roblm.planners.answers.reader import FORMS, Mapped, Vocabulary, answer_counts, map_answer, mapped_plans

__all__ = ["FORMS", "Mapped", "Vocabulary", "answer_counts", "map_answer", "mapped_plans"]
