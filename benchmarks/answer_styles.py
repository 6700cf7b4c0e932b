"""Answers in six styles instruction-tuned models write that the suite (`answer_suite.py`) has few of: markdown with
explanation bullets under each step, bold names with arrows, a preamble and a postscript around the plan, a
markdown table, one arrow chain, and a remark after each step. Written for issue 43, in two parts: TUNING (what
the reader was mended on) and HELD_OUT (the same styles on other trials and in other words, read once the mending
was done, never looked at before). Each answer means its trial's expert plan (keyed as the suite keys them)."""
from __future__ import annotations

TUNING: list[tuple[str, str, int, str]] = []
HELD_OUT: list[tuple[str, str, int, str]] = []


def T(style: str, trial: str, annotation: int, text: str) -> None:
    TUNING.append((style, trial, annotation, text.strip("\n")))


def H(style: str, trial: str, annotation: int, text: str) -> None:
    HELD_OUT.append((style, trial, annotation, text.strip("\n")))


# ---- tuning ------------------------------------------------------------------------------------------------------
T("md_why_bullets", "548273", 0, """## Plan

1. **Go to the dresser**
   - *Why:* the keys are lying on the dresser next to the remote.
2. **Pick up the keys**
   - *Why:* we need them in hand to look at them.
3. **Go to the desk lamp**
   - *Why:* the lamp stands on the dresser too.
4. **Turn on the desk lamp**
   - *Result:* the keys can be examined in its light.""")
T("md_why_bullets", "706186", 0, """1. **Navigate to the counter top.**
   - Reason: the spray bottle is usually kept by the sink on the counter.
2. **Pick up the spray bottle.**
   - Reason: it must be carried to the toilet.
3. **Go to the toilet.**
   - Note: the water tank is at the back.
4. **Place the spray bottle on the toilet.**
   - Outcome: the bottle stands on the tank, as asked.""")
T("md_why_bullets", "512424", 0, """**Step-by-step plan**

1. Go to the shelf
   - Explanation: the plate is on the shelf near the window.
2. Pick up the plate
3. Go to the fridge
   - Explanation: the fridge is what chills things.
4. Cool the plate in the fridge
5. Go to the cabinet
   - Explanation: any cabinet will do; pick the closest one to the fridge.
6. Put the plate in the cabinet""")

T("bold_arrows", "229696", 0, """1. **Go to** → **sofa**
2. **Pick up** → **box**
3. **Go to** → **dresser**
4. **Put** → **box** → **dresser**""")
T("bold_arrows", "563086", 0, """- **GotoLocation** → countertop
- **PickupObject** → salt shaker
- **GotoLocation** → cabinet
- **PutObject** → salt shaker → cabinet""")
T("bold_arrows", "749030", 0, """**Plan:**
1. **Navigate** → Sink basin
2. **Pick up** → Apple
3. **Navigate** → Microwave
4. **Heat** → Apple (in the microwave)
5. **Navigate** → Sink basin
6. **Place** → Apple → Sink basin""")

T("preamble_postscript", "810052", 0, """Certainly! As a household robot, I'll examine the CD under the lamp. To do that I first need to find the CD,
which is most likely on the desk, and then switch on a lamp near it. Here's my plan:

1. Go to the desk.
2. Pick up the CD.
3. Go to the desk lamp.
4. Turn on the desk lamp.

This plan ensures the CD is examined in good light. If the lamp is already on, I would simply look at the CD.""")
T("preamble_postscript", "273910", 0, """Great question! Cleaning an egg before putting it away is a good habit. Let me think about where everything is:
the egg is on the counter, the sink is next to it and the microwave is above the stove.

Plan:
1. Go to the countertop
2. Pick up the egg
3. Go to the sink
4. Clean the egg
5. Go to the microwave
6. Put the egg in the microwave

Note that the microwave door has to be open before the egg goes in; I'll close it afterwards. Hope this helps!""")
T("preamble_postscript", "920681", 0, """I understand the task: two books have to go from the bed to the desk. Since I can only carry one object at a
time, I'll make two trips.

1. Go to the bed
2. Pick up a book
3. Go to the desk
4. Put the book on the desk
5. Go to the bed
6. Pick up the other book
7. Go to the desk
8. Put the second book on the desk

After these eight steps both books are on the desk and the bed is clear.""")

T("md_table", "433487", 0, """| Step | Action | Object | Target |
|------|--------|--------|--------|
| 1 | GotoLocation | shelf | |
| 2 | PickupObject | mug | |
| 3 | GotoLocation | desk | |
| 4 | PutObject | mug | desk |""")
T("md_table", "412044", 0, """Here is the plan as a table:

| # | Action | Argument(s) |
|---|--------|-------------|
| 1 | Go to | dining table |
| 2 | Pick up | wine bottle |
| 3 | Go to | fridge |
| 4 | Cool | wine bottle |
| 5 | Go to | dining table |
| 6 | Put | wine bottle, dining table |""")
T("md_table", "171346", 0, """| # | What the robot does |
|---|---------------------|
| 1 | Walk to the counter |
| 2 | Pick up the lettuce |
| 3 | Walk to the fridge |
| 4 | Chill the lettuce in the fridge |
| 5 | Walk to the sink |
| 6 | Put the lettuce in the sink |""")

T("arrow_chain", "953970", 0, """Armchair → pick up laptop → floor lamp → turn on floor lamp""")
T("arrow_chain", "335717", 0, """Plan: go to coffee machine → take mug → go to microwave → heat mug → go to cabinet → put mug in cabinet""")
T("arrow_chain", "425142", 0, """GotoLocation(countertop) -> PickupObject(egg) -> GotoLocation(microwave) -> HeatObject(egg) -> \
GotoLocation(garbagecan) -> PutObject(egg, garbagecan)""")

T("remark_after_each", "511866", 0, """1. Go to the countertop (the butter knife is next to the toaster).
2. Pick up the butter knife (careful, hold it by the handle).
3. Go to the sink basin (it's just to the left).
4. Clean the butter knife (rinse it under the tap).
5. Go to a drawer (the one below the counter is empty).
6. Put the butter knife in the drawer (and close it).""")
T("remark_after_each", "648218", 0, """1. Go to the counter top — the egg sits beside the bread.
2. Pick up the egg — gently, it breaks easily.
3. Go to the fridge — it's at the end of the kitchen.
4. Cool the egg — leave it inside for a moment, then take it out.
5. Go to the sink — right under the window.
6. Put the egg in the sink — done.""")
T("remark_after_each", "479585", 0, """Step 1: Go to the sofa. Credit cards often end up between the cushions.
Step 2: Pick up the credit card. It is small, so grab it carefully.
Step 3: Go to the floor lamp. It is the tall one in the corner.
Step 4: Switch on the floor lamp. Now the card can be examined.""")

# ---- held out: the same styles, other trials, other words (read once, after the mending) ------------------------
H("md_why_bullets", "433487", 1, """### Steps

1. **Walk over to the shelf**
   - The mug sits on the lower shelf of the desk.
2. **Grab the mug**
   - Hold it by the handle.
3. **Walk to the desk**
   - It is right next to the shelf.
4. **Set the mug on the desk**
   - Done: the mug is now on the desk surface.""")
H("md_why_bullets", "222432", 0, """1. **Go to the countertop.**
   - *Why:* the spatula is lying by the stove.
2. **Pick up the spatula.**
3. **Go to the sink basin.**
   - *Why:* that is where it can be washed.
4. **Clean the spatula.**
   - *Tip:* rinse both sides.
5. **Go to a drawer.**
   - *Why:* utensils are kept in the drawers.
6. **Put the spatula in the drawer.**""")
H("md_why_bullets", "796540", 0, """Here's what I'd do:

1. **Go to the countertop**
   - A bar of soap is on the counter by the sink.
2. **Pick up the soap bar**
3. **Go to the cabinet**
   - The cabinet is below the sink.
4. **Put the soap bar in the cabinet**
5. **Go to the sink basin**
   - The second bar is in the basin.
6. **Pick up the soap bar**
7. **Go to the cabinet**
8. **Put the soap bar in the cabinet**
   - Both bars are now stored away.""")
H("md_why_bullets", "980666", 0, """1. **Go to the sink basin**
   - The fork is in the sink.
2. **Pick up the fork**
3. **Go to the cup**
   - The glass is on the counter next to the sink.
4. **Put the fork in the cup**
5. **Pick up the cup**
   - With the fork inside it.
6. **Go to the dining table**
   - In front of the glass pitcher.
7. **Put the cup on the dining table**""")

H("bold_arrows", "706186", 1, """1. **Go to** → **counter top**
2. **Take** → **spray bottle**
3. **Go to** → **toilet**
4. **Put** → **spray bottle** → **toilet**""")
H("bold_arrows", "171346", 1, """- **Navigate** → countertop
- **Pick up** → lettuce
- **Navigate** → fridge
- **Cool** → lettuce
- **Navigate** → sink basin
- **Put** → lettuce → sink basin""")
H("bold_arrows", "482365", 0, """**Plan**
1. **GotoLocation** → sofa
2. **PickupObject** → keychain
3. **GotoLocation** → shelf
4. **PutObject** → keychain → shelf
5. **GotoLocation** → armchair
6. **PickupObject** → keychain
7. **GotoLocation** → shelf
8. **PutObject** → keychain → shelf""")
H("bold_arrows", "548273", 1, """1. **Go to** → Dresser
2. **Pick up** → Keys
3. **Go to** → Desk lamp
4. **Turn on** → Desk lamp""")

H("preamble_postscript", "563086", 1, """Sure, I can help with that! The salt shaker is on the counter and has to go into a cabinet. Here is the plan I
came up with:

1. Go to the countertop.
2. Pick up the salt shaker.
3. Go to the cabinet.
4. Put the salt shaker in the cabinet.

That's it! The shaker will be stored in the cabinet. Let me know if you'd like me to do anything else.""")
H("preamble_postscript", "412044", 1, """Okay. To set a chilled bottle of wine on the table, the bottle has to be cooled in the fridge first.

My plan:
1. Go to the dining table
2. Pick up the wine bottle
3. Go to the fridge
4. Cool the wine bottle
5. Go to the dining table
6. Put the wine bottle on the dining table

The bottle ends up cold and back on the table where it started.""")
H("preamble_postscript", "527010", 0, """Let me break this task down. There are two rolls of toilet paper: one on the toilet and one on the holder.
Both go to the cabinet under the sink.

1. Go to the toilet
2. Pick up the toilet paper
3. Go to the cabinet
4. Put the toilet paper in the cabinet
5. Go to the toilet paper hanger
6. Pick up the toilet paper
7. Go to the cabinet
8. Put the toilet paper in the cabinet

Following these steps, both rolls end up in the cabinet. Remember to open the cabinet door first.""")
H("preamble_postscript", "749030", 1, """As an embodied agent in this kitchen, I will heat the apple in the microwave and bring it back.

Plan:
1. Go to the sink basin
2. Pick up the apple
3. Go to the microwave
4. Heat the apple
5. Go to the sink basin
6. Put the apple in the sink basin

I hope this plan is what you need.""")

H("md_table", "920681", 1, """| Step | Action | Object | Destination |
|---|---|---|---|
| 1 | GotoLocation | bed | |
| 2 | PickupObject | book | |
| 3 | GotoLocation | desk | |
| 4 | PutObject | book | desk |
| 5 | GotoLocation | bed | |
| 6 | PickupObject | book | |
| 7 | GotoLocation | desk | |
| 8 | PutObject | book | desk |""")
H("md_table", "810052", 1, """| # | Action | Argument(s) |
|---|---|---|
| 1 | Go to | desk |
| 2 | Pick up | CD |
| 3 | Go to | desk lamp |
| 4 | Turn on | desk lamp |""")
H("md_table", "273910", 1, """The plan:

| # | Step |
|---|------|
| 1 | Walk to the countertop |
| 2 | Pick up the egg |
| 3 | Walk to the sink |
| 4 | Wash the egg |
| 5 | Walk to the microwave |
| 6 | Put the egg in the microwave |""")
H("md_table", "335717", 1, """| Step | Action | Target |
|------|--------|--------|
| 1 | Go to | coffee machine |
| 2 | Pick up | mug |
| 3 | Go to | microwave |
| 4 | Heat | mug |
| 5 | Go to | cabinet |
| 6 | Put | mug, cabinet |""")

H("arrow_chain", "229696", 1, """Sofa → pick up box → dresser → put box on dresser""")
H("arrow_chain", "512424", 1, """go to shelf → pick up plate → go to fridge → cool plate → go to cabinet → put plate in cabinet""")
H("arrow_chain", "479585", 1, """GotoLocation(sofa) → PickupObject(creditcard) → GotoLocation(floorlamp) → ToggleObject(floorlamp)""")
H("arrow_chain", "648218", 1, """countertop -> take egg -> fridge -> cool egg -> sink -> put egg in sink""")

H("remark_after_each", "433487", 2, """1. Go to the shelf (the mug is on the second shelf).
2. Pick up the mug (it's empty).
3. Go to the desk (a few steps to the right).
4. Put the mug on the desk (next to the laptop).""")
H("remark_after_each", "425142", 1, """1. Go to the countertop — the egg is by the stove.
2. Pick up the egg — carefully.
3. Go to the microwave — above the counter.
4. Heat the egg — about thirty seconds.
5. Go to the garbage can — the black bin by the door.
6. Put the egg in the garbage can — done.""")
H("remark_after_each", "511866", 1, """Step 1: Go to the counter top. The butter knife is on the counter.
Step 2: Pick up the butter knife. Grab it by the handle.
Step 3: Go to the sink. It is to the left of the stove.
Step 4: Rinse the butter knife. Use the tap.
Step 5: Go to the drawer. The top one is empty.
Step 6: Put the butter knife in the drawer. Then close it.""")
H("remark_after_each", "953970", 1, """1. Go to the armchair (the laptop is on the seat).
2. Pick up the laptop (close the lid first).
3. Go to the floor lamp (in the corner of the room).
4. Turn on the floor lamp (to see the laptop).""")
