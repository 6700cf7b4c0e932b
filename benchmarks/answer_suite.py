"""Answers written by hand the way instruction-tuned models answer roblm's planning prompt, for the sample's validation
trials (keyed by the trial id's last 6 digits and an annotation), each meaning that trial's expert plan.

21 styles (the last, `mixed`, holds many further ways written once or twice each), over all seven task types. A style is a way of writing, not a template: the answers in it differ in
wording, names, pronouns and the remarks around the plan."""
from __future__ import annotations

SUITE: list[tuple[str, str, int, str]] = []


def A(style: str, trial: str, annotation: int, text: str) -> None:
    SUITE.append((style, trial, annotation, text.strip("\n")))


# ---- the grammar's own form, written loosely ------------------------------------------------------------------
A("grammar_loose", "706186", 0, "0.GotoLocation(Counter Top) 1.PickupObject(Spray Bottle) 2.GotoLocation(Toilet) "
  "3.PutObject(Spray Bottle, Toilet)")
A("grammar_loose", "412044", 1, "0. GotoLocation(DiningTable)\n1. PickupObject(WineBottle)\n2. GotoLocation(Fridge)\n"
  "3. CoolObject(WineBottle)\n4. GotoLocation(DiningTable)\n5. PutObject(WineBottle, DiningTable)")
A("grammar_loose", "563086", 2, "0.GotoLocation(countertop) 1.PickupObject(salt shaker) 2.GotoLocation(cabinet) "
  "3.PutObject(salt shaker, cabinet)")
A("grammar_loose", "810052", 0, "0.GotoLocation(Desk) 1.PickupObject(CD) 2.GotoLocation(DeskLamp) "
  "3.ToggleObject(DeskLamp)")
A("grammar_loose", "222432", 1, "0.GotoLocation( CounterTop ) 1.PickupObject( Spatula ) 2.GotoLocation( SinkBasin ) "
  "3.CleanObject( Spatula ) 4.GotoLocation( Drawer ) 5.PutObject( Spatula , Drawer )")

# ---- numbered THOR calls ----------------------------------------------------------------------------------------
A("numbered_calls", "229696", 0, """Plan:
1. GotoLocation(Sofa)
2. PickupObject(Box)
3. GotoLocation(Dresser)
4. PutObject(Box, Dresser)""")
A("numbered_calls", "512424", 2, """1. GotoLocation(Shelf)
2. PickupObject(Plate)
3. GotoLocation(Fridge)
4. CoolObject(Plate)
5. GotoLocation(Cabinet)
6. PutObject(Plate, Cabinet)""")
A("numbered_calls", "749030", 0, """Here is the high-level plan:

1. GotoLocation(SinkBasin) - the apple is in the sink
2. PickupObject(Apple)
3. GotoLocation(Microwave)
4. HeatObject(Apple)
5. GotoLocation(SinkBasin)
6. PutObject(Apple, SinkBasin)""")
A("numbered_calls", "920681", 1, """Step 1: GotoLocation(Bed)
Step 2: PickupObject(Book)
Step 3: GotoLocation(Desk)
Step 4: PutObject(Book, Desk)
Step 5: GotoLocation(Bed)
Step 6: PickupObject(Book)
Step 7: GotoLocation(Desk)
Step 8: PutObject(Book, Desk)""")
A("numbered_calls", "908074", 0, """1) GotoLocation(CounterTop)
2) PickupObject(ButterKnife)
3) GotoLocation(Pan)
4) PutObject(ButterKnife, Pan)
5) PickupObject(Pan)
6) GotoLocation(SinkBasin)
7) PutObject(Pan, SinkBasin)""")

# ---- function calls with quoted, keyword or snake_case arguments ----------------------------------------------
A("function_kwargs", "335717", 0, """```
navigate_to(location="coffee_machine")
pick_up(object="mug")
navigate_to(location="microwave")
heat(object="mug")
navigate_to(location="cabinet")
put(object="mug", receptacle="cabinet")
```""")
A("function_kwargs", "171346", 1, """go_to('countertop')
pickup('lettuce')
go_to('fridge')
cool('lettuce')
go_to('sink')
place('lettuce', 'sink')""")
A("function_kwargs", "548273", 2, """goto(target="dresser"); pickup(obj="keychain"); goto(target="desk_lamp"); """
  """toggle(obj="desk_lamp")""")
A("function_kwargs", "796540", 1, """- walk_to("countertop")
- grab("soap_bar")
- walk_to("cabinet")
- put_object("soap_bar", "cabinet")
- walk_to("sink_basin")
- grab("soap_bar")
- walk_to("cabinet")
- put_object("soap_bar", "cabinet")""")
A("function_kwargs", "273910", 0, """GotoLocation(location='CounterTop')
PickupObject(object='Egg')
GotoLocation(location='SinkBasin')
CleanObject(object='Egg')
GotoLocation(location='Microwave')
PutObject(object='Egg', receptacle='Microwave')""")

# ---- calls with an argument more than the grammar has, ToggleObjectOn, ids ------------------------------------
A("calls_extra", "335717", 2, """1. GotoLocation(CoffeeMachine)
2. PickupObject(Mug, CoffeeMachine)
3. GotoLocation(Microwave)
4. HeatObject(Mug, Microwave)
5. GotoLocation(Cabinet)
6. PutObject(Mug, Cabinet)""")
A("calls_extra", "953970", 0, """GotoLocation(ArmChair)
PickupObject(Laptop)
GotoLocation(FloorLamp)
ToggleObjectOn(FloorLamp)""")
A("calls_extra", "412044", 0, """1. GotoLocation(DiningTable)
2. PickupObject(WineBottle)
3. GotoLocation(Fridge)
4. CoolObject(WineBottle, Fridge)
5. GotoLocation(DiningTable)
6. PutObject(WineBottle, DiningTable)""")
A("calls_extra", "511866", 1, """GotoLocation(CounterTop_1)
PickupObject(ButterKnife_1)
GotoLocation(SinkBasin_1)
CleanObject(ButterKnife_1, SinkBasin_1)
GotoLocation(Drawer_2)
PutObject(ButterKnife_1, Drawer_2)""")
A("calls_extra", "479585", 2, """GotoLocation(Sofa)
PickupObject(CreditCard|-01.20|+00.45|+02.10)
GotoLocation(FloorLamp)
ToggleObjectOn(FloorLamp)""")

# ---- JSON lists of objects --------------------------------------------------------------------------------------
A("json_objects", "706186", 1, """```json
[
  {"action": "GotoLocation", "object": "countertop"},
  {"action": "PickupObject", "object": "spraybottle"},
  {"action": "GotoLocation", "object": "toilet"},
  {"action": "PutObject", "object": "spraybottle", "receptacle": "toilet"}
]
```""")
A("json_objects", "648218", 2, """[{"action": "GotoLocation", "target": "CounterTop"},
 {"action": "PickupObject", "target": "Egg"},
 {"action": "GotoLocation", "target": "Fridge"},
 {"action": "CoolObject", "target": "Egg"},
 {"action": "GotoLocation", "target": "SinkBasin"},
 {"action": "PutObject", "target": "Egg", "destination": "SinkBasin"}]""")
A("json_objects", "143408", 1, """```json
[
  {"step": 1, "action": "GotoLocation", "args": ["diningtable"]},
  {"step": 2, "action": "PickupObject", "args": ["ladle"]},
  {"step": 3, "action": "GotoLocation", "args": ["plate"]},
  {"step": 4, "action": "PutObject", "args": ["ladle", "plate"]},
  {"step": 5, "action": "PickupObject", "args": ["plate"]},
  {"step": 6, "action": "GotoLocation", "args": ["countertop"]},
  {"step": 7, "action": "PutObject", "args": ["plate", "countertop"]}
]
```""")
A("json_objects", "425142", 1, """[
  {"name": "GotoLocation", "location": "countertop", "reason": "the egg is on the counter"},
  {"name": "PickupObject", "object": "egg"},
  {"name": "GotoLocation", "location": "microwave"},
  {"name": "HeatObject", "object": "egg", "reason": "the task asks for a heated egg"},
  {"name": "GotoLocation", "location": "garbage can"},
  {"name": "PutObject", "object": "egg", "location": "garbage can"}
]""")
A("json_objects", "433487", 0, """[{"act": "go", "obj": "shelf"}, {"act": "pickup", "obj": "mug"}, """
  """{"act": "go", "obj": "desk"}, {"act": "put", "obj": "mug", "recep": "desk"}]""")

# ---- JSON objects wrapping the plan, after a preamble -----------------------------------------------------------
A("json_wrapped", "482365", 0, """Sure, here is the plan as JSON:

```json
{
  "goal": "Put two sets of keys on a shelf.",
  "plan": [
    {"action": "GotoLocation", "arguments": ["sofa"]},
    {"action": "PickupObject", "arguments": ["keychain"]},
    {"action": "GotoLocation", "arguments": ["shelf"]},
    {"action": "PutObject", "arguments": ["keychain", "shelf"]},
    {"action": "GotoLocation", "arguments": ["armchair"]},
    {"action": "PickupObject", "arguments": ["keychain"]},
    {"action": "GotoLocation", "arguments": ["shelf"]},
    {"action": "PutObject", "arguments": ["keychain", "shelf"]}
  ]
}
```

This moves both key chains to the shelf.""")
A("json_wrapped", "527010", 0, """{"steps": [
  {"id": 0, "action": "GotoLocation", "parameters": {"location": "toilet"}},
  {"id": 1, "action": "PickupObject", "parameters": {"object": "toilet paper"}},
  {"id": 2, "action": "GotoLocation", "parameters": {"location": "cabinet"}},
  {"id": 3, "action": "PutObject", "parameters": {"object": "toilet paper", "receptacle": "cabinet"}},
  {"id": 4, "action": "GotoLocation", "parameters": {"location": "toilet paper hanger"}},
  {"id": 5, "action": "PickupObject", "parameters": {"object": "toilet paper"}},
  {"id": 6, "action": "GotoLocation", "parameters": {"location": "cabinet"}},
  {"id": 7, "action": "PutObject", "parameters": {"object": "toilet paper", "receptacle": "cabinet"}}
]}""")
A("json_wrapped", "511866", 0, """Here's my plan:
{"high_level_plan": [["GotoLocation", "countertop"], ["PickupObject", "butterknife"], ["GotoLocation", "sinkbasin"],
["CleanObject", "butterknife"], ["GotoLocation", "drawer"], ["PutObject", "butterknife", "drawer"]]}""")
A("json_wrapped", "548273", 1, """```json
{"task": "look_at_obj_in_light", "actions": [
  {"type": "GotoLocation", "target": "Dresser"},
  {"type": "PickupObject", "target": "KeyChain"},
  {"type": "GotoLocation", "target": "DeskLamp"},
  {"type": "ToggleObject", "target": "DeskLamp"}
]}
```""")
A("json_wrapped", "171346", 2, """The plan:
```json
{"plan": [
  {"step": 1, "action": "GotoLocation", "object": "CounterTop", "description": "walk to the counter"},
  {"step": 2, "action": "PickupObject", "object": "Lettuce", "description": "grab the lettuce"},
  {"step": 3, "action": "GotoLocation", "object": "Fridge", "description": "go to the fridge"},
  {"step": 4, "action": "CoolObject", "object": "Lettuce", "description": "chill it"},
  {"step": 5, "action": "GotoLocation", "object": "SinkBasin", "description": "go to the sink"},
  {"step": 6, "action": "PutObject", "object": "Lettuce", "receptacle": "SinkBasin", "description": "put it in"}
]}
```
Let me know if you want a different format.""")

# ---- tool calls ---------------------------------------------------------------------------------------------------
A("tool_calls", "229696", 2, """[
  {"name": "navigate", "arguments": {"destination": "sofa"}},
  {"name": "pick_up", "arguments": {"object": "box"}},
  {"name": "navigate", "arguments": {"destination": "dresser"}},
  {"name": "put", "arguments": {"object": "box", "receptacle": "dresser"}}
]""")
A("tool_calls", "749030", 2, """{"tool_calls": [
 {"type": "function", "function": {"name": "GotoLocation", "arguments": "{\\"location\\": \\"sinkbasin\\"}"}},
 {"type": "function", "function": {"name": "PickupObject", "arguments": "{\\"object\\": \\"apple\\"}"}},
 {"type": "function", "function": {"name": "GotoLocation", "arguments": "{\\"location\\": \\"microwave\\"}"}},
 {"type": "function", "function": {"name": "HeatObject", "arguments": "{\\"object\\": \\"apple\\"}"}},
 {"type": "function", "function": {"name": "GotoLocation", "arguments": "{\\"location\\": \\"sinkbasin\\"}"}},
 {"type": "function", "function": {"name": "PutObject", "arguments": "{\\"object\\": \\"apple\\", \\"receptacle\\": \\"sinkbasin\\"}"}}
]}""")
A("tool_calls", "810052", 1, """[{"tool": "go_to", "args": {"target": "desk"}},
 {"tool": "pick_up", "args": {"target": "cd"}},
 {"tool": "go_to", "args": {"target": "desk lamp"}},
 {"tool": "turn_on", "args": {"target": "desk lamp"}}]""")
A("tool_calls", "222432", 0, """[
  {"function": "GotoLocation", "params": ["CounterTop"]},
  {"function": "PickupObject", "params": ["Spatula"]},
  {"function": "GotoLocation", "params": ["SinkBasin"]},
  {"function": "CleanObject", "params": ["Spatula"]},
  {"function": "GotoLocation", "params": ["Drawer"]},
  {"function": "PutObject", "params": ["Spatula", "Drawer"]}
]""")
A("tool_calls", "460615", 1, """[
  {"action_name": "goto", "target_object": "sink"},
  {"action_name": "pickup", "target_object": "glass bottle"},
  {"action_name": "goto", "target_object": "plate"},
  {"action_name": "put", "target_object": "glass bottle", "target_receptacle": "plate"},
  {"action_name": "pickup", "target_object": "plate"},
  {"action_name": "goto", "target_object": "sink"},
  {"action_name": "put", "target_object": "plate", "target_receptacle": "sink"}
]""")

# ---- Python lists of tuples -------------------------------------------------------------------------------------
A("python_tuples", "563086", 0, """```python
plan = [
    ("GotoLocation", "countertop"),
    ("PickupObject", "saltshaker"),
    ("GotoLocation", "cabinet"),
    ("PutObject", "saltshaker", "cabinet"),
]
```""")
A("python_tuples", "920681", 0, """[('GotoLocation', 'bed'), ('PickupObject', 'book'), ('GotoLocation', 'desk'),
 ('PutObject', 'book', 'desk'), ('GotoLocation', 'bed'), ('PickupObject', 'book'), ('GotoLocation', 'desk'),
 ('PutObject', 'book', 'desk')]""")
A("python_tuples", "980666", 1, """Here is the plan in Python:
```python
steps = [
    ('GotoLocation', 'SinkBasin'),
    ('PickupObject', 'Fork'),
    ('GotoLocation', 'Cup'),
    ('PutObject', 'Fork', 'Cup'),
    ('PickupObject', 'Cup'),
    ('GotoLocation', 'DiningTable'),
    ('PutObject', 'Cup', 'DiningTable'),
]
```""")
A("python_tuples", "425142", 2, """plan = [("GotoLocation", ["CounterTop"]), ("PickupObject", ["Egg"]), ("GotoLocation", ["Microwave"]),
        ("HeatObject", ["Egg"]), ("GotoLocation", ["GarbageCan"]), ("PutObject", ["Egg", "GarbageCan"])]""")
A("python_tuples", "479585", 0, """[
    ("go_to", "sofa"),
    ("pick_up", "credit card"),
    ("go_to", "floor lamp"),
    ("toggle_on", "floor lamp"),
]""")

# ---- ALFWorld's commands ----------------------------------------------------------------------------------------
A("alfworld", "706186", 2, """go to countertop 1
take spraybottle 1 from countertop 1
go to toilet 1
put spraybottle 1 in/on toilet 1""")
A("alfworld", "548273", 0, """> go to dresser 1
> take keychain 2 from dresser 1
> go to desklamp 1
> use desklamp 1""")
A("alfworld", "335717", 1, """1. go to coffeemachine 1
2. take mug 1 from coffeemachine 1
3. go to microwave 1
4. heat mug 1 with microwave 1
5. go to cabinet 3
6. open cabinet 3
7. put mug 1 in/on cabinet 3""")
A("alfworld", "648218", 0, """go to countertop 2
take egg 1 from countertop 2
go to fridge 1
cool egg 1 with fridge 1
go to sinkbasin 1
put egg 1 in/on sinkbasin 1""")
A("alfworld", "273910", 2, """go to countertop 1
take egg 2 from countertop 1
go to sinkbasin 1
clean egg 2 with sinkbasin 1
go to microwave 1
open microwave 1
move egg 2 to microwave 1
close microwave 1""")

# ---- markdown with bold action names ----------------------------------------------------------------------------
A("markdown_bold", "512424", 0, """**Plan:**

1. **Go to** the shelf.
2. **Pick up** the plate.
3. **Go to** the fridge.
4. **Cool** the plate in the fridge.
5. **Go to** the cabinet.
6. **Put** the plate in the cabinet.""")
A("markdown_bold", "433487", 1, """1. **GotoLocation** – shelf
2. **PickupObject** – mug
3. **GotoLocation** – desk
4. **PutObject** – mug on the desk""")
A("markdown_bold", "908074", 1, """### Plan
- **Navigate** to the countertop
- **Pick up** the butter knife
- **Navigate** to the pan
- **Place** the butter knife in the pan
- **Pick up** the pan
- **Navigate** to the sink
- **Place** the pan in the sink""")
A("markdown_bold", "796540", 0, """**Step 1:** Walk to the countertop.
**Step 2:** Pick up the bar of soap.
**Step 3:** Walk to the cabinet.
**Step 4:** Put the soap bar in the cabinet.
**Step 5:** Go to the sink basin.
**Step 6:** Pick up the second bar of soap.
**Step 7:** Return to the cabinet.
**Step 8:** Put the soap in the cabinet too.""")
A("markdown_bold", "953970", 1, """1. **Go to the armchair.**
2. **Pick up the laptop.**
3. **Go to the floor lamp.**
4. **Turn on the floor lamp.**""")

# ---- numbered sentences with explanations beneath, a preamble and a closing remark -------------------------------
A("markdown_explained", "548273", 2, """Sure! Here's a plan to examine the keys under the lamp:

1. Go to the dresser.
   - You'll find the keys there.
2. Pick up the keys.
   - Grab them with one hand.
3. Go to the desk lamp.
   - It is also on the dresser.
4. Turn on the lamp.
   - Now you can examine the keys in the light.

Let me know if you need anything else!""")
A("markdown_explained", "412044", 2, """To complete this task, follow these steps:

1. **Go to the dining table** – the wine bottle is on the white table.
2. **Pick up the wine bottle.**
3. **Go to the fridge.**
4. **Chill the wine bottle** – open the fridge, place it inside, wait, and take it out.
5. **Return to the dining table.**
6. **Set the wine bottle on the table**, next to the yellow knife.

I hope this helps!""")
A("markdown_explained", "460615", 2, """Here is how the robot can do it:

1. Walk to the sink.
   * The glass bottle is sitting in the sink basin.
2. Take the glass bottle.
3. Head to the plate.
   * The plate is on the counter, to the left.
4. Put the bottle on the plate.
5. Pick up the plate with the bottle on it.
6. Go back to the sink.
7. Place the plate in the sink.

This way both the plate and the jug end up in the sink.""")
A("markdown_explained", "143408", 0, """Sure! Here's a plan to put a plate with a ladle on the counter:

1. Go to the dining table.
   - The ladle is on the table.
2. Pick up the ladle.
3. Go to the plate.
4. Put the ladle on the plate.
5. Pick up the plate.
   - Be careful not to drop the ladle.
6. Go to the counter.
7. Put the plate on the counter.

Note: the plate must stay level.""")
A("markdown_explained", "527010", 1, """Okay, here's what the robot should do:

1. Go to the toilet. The toilet paper is on the back of it.
2. Grab the toilet paper.
3. Go to the cupboard under the sink.
4. Put the toilet paper in the cupboard.
5. Go to the toilet paper holder.
6. Take the roll of toilet paper off the holder.
7. Go back to the cupboard.
8. Put it in the cupboard as well.

That's it – both rolls are now stored in the cabinet.""")

# ---- a paragraph of prose ---------------------------------------------------------------------------------------
A("prose_paragraph", "563086", 1, "First, go to the counter and pick up the salt shaker. Then walk over to the cabinet "
  "above the counter and put the salt shaker inside it.")
A("prose_paragraph", "229696", 1, "To do this, the robot should head to the couch and grab the box. Next it should "
  "carry it over to the dresser and set it down on top.")
A("prose_paragraph", "749030", 1, "I would go to the sink, pick up the apple, then walk to the microwave and heat it "
  "up. After that I'd return to the sink and place the apple back in it.")
A("prose_paragraph", "171346", 0, "Go to the countertop and take the lettuce. Bring it to the fridge and cool it. "
  "Finally, go to the sink and put the chilled lettuce in the sink basin.")
A("prose_paragraph", "810052", 2, "Walk to the desk, pick up the CD, then go to the desk lamp and switch it on so "
  "that you can examine the CD by its light.")

# ---- chatty numbered steps with phrasal verbs ---------------------------------------------------------------------
A("chatty_phrasal", "229696", 0, """Sure! Here's a plan to move the box from the couch to the dresser:

1. Proceed to the couch.
2. Pick the box up.
3. Make your way to the dresser.
4. Set the box down on the dresser.

Let me know if you'd like more detail!""")
A("chatty_phrasal", "953970", 2, """Happy to help! Here's the plan:

1. Make your way over to the armchair.
2. Pick the laptop up off the armchair.
3. Head over to the floor lamp.
4. Turn the lamp on.

Hope this helps!""")
A("chatty_phrasal", "273910", 1, """Great question! Here's how to rinse the egg and put it in the microwave:

1. Head over to the counter.
2. Pick the egg up.
3. Proceed to the sink.
4. Rinse the egg off in the sink.
5. Make your way to the microwave.
6. Open the microwave.
7. Put the egg inside.
8. Close the microwave door.

Enjoy!""")
A("chatty_phrasal", "335717", 0, """Absolutely! Here's a step-by-step plan:

1. Walk over to the coffee maker.
2. Pick up the coffee mug.
3. Bring it over to the microwave.
4. Heat the mug up in the microwave.
5. Make your way to the cabinet.
6. Put the mug away in the cabinet.

I hope this helps!""")
A("chatty_phrasal", "433487", 2, """Of course! Here's what to do:

1. Proceed to the shelf.
2. Take the mug off the shelf.
3. Make your way over to the desk.
4. Put the mug down on the desk.

Let me know if there's anything else I can help with.""")

# ---- pronouns and everyday names ----------------------------------------------------------------------------------
A("pronouns_everyday", "511866", 2, """1. Go to the kitchen counter.
2. Pick up the butter knife.
3. Go to the sink.
4. Wash it.
5. Go to the drawer.
6. Put it in the drawer.""")
A("pronouns_everyday", "425142", 0, """1. Walk to the counter.
2. Grab the egg.
3. Walk to the microwave.
4. Heat it in the microwave.
5. Walk to the trash can.
6. Throw it in the trash can.""")
A("pronouns_everyday", "648218", 1, """1. Head to the counter.
2. Pick up the egg.
3. Head to the refrigerator.
4. Chill it in the refrigerator.
5. Head to the sink.
6. Put it in the sink.""")
A("pronouns_everyday", "412044", 1, """1. Go to the table.
2. Pick up the bottle of wine.
3. Go to the refrigerator.
4. Cool it.
5. Go back to the table.
6. Place it on the table.""")
A("pronouns_everyday", "482365", 2, """1. Go to the couch.
2. Pick up the keys.
3. Go to the shelf.
4. Put them on the shelf.
5. Go to the armchair.
6. Pick up the other set of keys.
7. Go to the shelf.
8. Put them on the shelf too.""")
A("pronouns_everyday", "479585", 1, """1. Go to the couch.
2. Pick up the credit card.
3. Go to the tall lamp.
4. Turn it on.""")

# ---- "Step N:" labels ---------------------------------------------------------------------------------------------
A("step_labels", "706186", 0, """Step 1: Navigate to the countertop.
Step 2: Pick up the spray bottle.
Step 3: Navigate to the toilet.
Step 4: Place the spray bottle on the toilet.""")
A("step_labels", "980666", 0, """Step 1 - Go to the sink.
Step 2 - Take the fork.
Step 3 - Go to the cup.
Step 4 - Put the fork in the cup.
Step 5 - Pick up the cup.
Step 6 - Go to the dining table.
Step 7 - Put the cup on the dining table.""")
A("step_labels", "000147", 1, """Step 1: Go to the countertop.
Step 2: Pick up the knife.
Step 3: Go to the apple.
Step 4: Slice the apple.
Step 5: Go to the dining table.
Step 6: Put the knife on the dining table.
Step 7: Go to the dining table.
Step 8: Pick up an apple slice.
Step 9: Go to the microwave.
Step 10: Heat the apple slice.
Step 11: Go to the dining table.
Step 12: Put the apple slice on the dining table.""")
A("step_labels", "796540", 2, """Step 1: Go to the counter top
Step 2: Pick up the soap bar
Step 3: Go to the cabinet
Step 4: Put the soap bar in the cabinet
Step 5: Go to the sink basin
Step 6: Pick up the soap bar
Step 7: Go to the cabinet
Step 8: Put the soap bar in the cabinet""")
A("step_labels", "920681", 2, """STEP 1. Go to the bed.
STEP 2. Pick up a book.
STEP 3. Go to the desk.
STEP 4. Put the book on the desk.
STEP 5. Go back to the bed.
STEP 6. Pick up the other book.
STEP 7. Go to the desk.
STEP 8. Put the book on the desk.""")

# ---- headings over sub-steps ------------------------------------------------------------------------------------
A("headings", "512424", 1, """### Step 1: Get the plate
- Go to the shelf.
- Pick up the plate.

### Step 2: Chill it
- Go to the fridge.
- Cool the plate in the fridge.

### Step 3: Put it away
- Go to the cabinet.
- Put the plate in the cabinet.""")
A("headings", "222432", 2, """**Getting the spatula**
1. Go to the countertop.
2. Pick up the spatula.

**Cleaning it**
3. Go to the sink.
4. Rinse the spatula.

**Putting it away**
5. Go to the drawer.
6. Put the spatula in the drawer.""")
A("headings", "527010", 2, """## First roll
1. Go to the toilet.
2. Pick up the toilet paper.
3. Go to the cabinet.
4. Put the toilet paper in the cabinet.

## Second roll
5. Go to the toilet paper hanger.
6. Pick up the toilet paper.
7. Go to the cabinet.
8. Put the toilet paper in the cabinet.""")
A("headings", "460615", 0, """**Plan**

*Phase 1 – load the plate*
- Go to the sink basin.
- Pick up the glass bottle.
- Go to the plate.
- Put the glass bottle on the plate.

*Phase 2 – move it*
- Pick up the plate.
- Go to the sink basin.
- Put the plate in the sink basin.""")
A("headings", "479585", 0, """# Plan

## Get the card
1. Go to the sofa.
2. Pick up the credit card.

## Light
3. Go to the floor lamp.
4. Turn on the floor lamp.""")

# ---- bulleted everyday sentences --------------------------------------------------------------------------------
A("bullets_everyday", "563086", 2, """- Head over to the kitchen counter
- Grab the salt
- Walk to the cabinet
- Put the salt in the cabinet""")
A("bullets_everyday", "000147", 0, """* Go to the counter
* Pick up the knife
* Walk to the apple
* Cut the apple into slices
* Go to the table
* Put the knife down on the table
* Go to the table
* Pick up a slice of apple
* Go to the microwave
* Warm the slice in the microwave
* Go to the table
* Put the slice on the table""")
A("bullets_everyday", "908074", 2, """• Go to the counter.
• Pick up the butter knife.
• Go over to the frying pan.
• Put the knife in the frying pan.
• Pick up the frying pan.
• Go to the sink.
• Put the frying pan in the sink.""")
A("bullets_everyday", "143408", 2, """- go to the kitchen table
- get the ladle
- go to the plate
- place the ladle onto the plate
- lift the plate
- go to the counter
- set the plate on the counter""")
A("bullets_everyday", "810052", 0, """- Go to the desk.
- Pick up the disc.
- Go to the lamp.
- Switch on the lamp.""")

# ---- THOR's names written in sentences --------------------------------------------------------------------------
A("thor_names_prose", "706186", 2, """1. Navigate to CounterTop.
2. Pick up SprayBottle.
3. Navigate to Toilet.
4. Put SprayBottle on Toilet.""")
A("thor_names_prose", "648218", 0, """1. Go to the CounterTop.
2. Pick up the Egg.
3. Go to the Fridge.
4. Cool the Egg using the Fridge.
5. Go to the SinkBasin.
6. Put the Egg in the SinkBasin.""")
A("thor_names_prose", "920681", 1, """1. Go to Bed.
2. Pick up Book.
3. Go to Desk.
4. Put Book on Desk.
5. Go to Bed.
6. Pick up Book.
7. Go to Desk.
8. Put Book on Desk.""")
A("thor_names_prose", "749030", 2, """1. Move to the Sink Basin.
2. Pick up the Apple.
3. Move to the Microwave.
4. Heat the Apple with the Microwave.
5. Move to the Sink Basin.
6. Place the Apple in the Sink Basin.""")
A("thor_names_prose", "953970", 2, """1. Go to ArmChair.
2. Pick up Laptop.
3. Go to FloorLamp.
4. Toggle FloorLamp.""")

# ---- one step per line, imperative, no numbering --------------------------------------------------------------------
A("plain_lines", "246067", 0, """Go to the dining table.
Pick up the tomato.
Go to the sink.
Put the tomato in the sink.
Pick up the knife.
Slice the tomato.
Put the knife in the sink.
Pick up the tomato.
Clean the knife.
Go to the microwave.
Put the tomato in the microwave.""")
A("plain_lines", "171346", 1, """Go to the counter top
Pick up the lettuce
Go to the fridge
Cool the lettuce
Go to the sink basin
Put the lettuce in the sink basin""")
A("plain_lines", "425142", 2, """Go to the countertop.
Pick up the egg.
Go to the microwave.
Microwave the egg.
Go to the garbage can.
Drop the egg in the garbage can.""")
A("plain_lines", "482365", 1, """Walk to the sofa.
Pick up the key chain.
Walk to the shelf.
Put the key chain on the shelf.
Walk to the armchair.
Pick up the key chain.
Walk to the shelf.
Put the key chain on the shelf.""")
A("plain_lines", "511866", 0, """Navigate to the countertop.
Grab the butter knife.
Navigate to the sink.
Rinse off the butter knife.
Navigate to the drawer.
Insert the butter knife into the drawer.""")

# ---- reasoning first, then the plan ------------------------------------------------------------------------------
A("reasoning_first", "222432", 0, """Let me think about this. The spatula is on the countertop. It needs to be cleaned,
which happens at the sink, and then it goes into a drawer.

Plan:
1. Go to the countertop.
2. Pick up the spatula.
3. Go to the sink.
4. Clean the spatula.
5. Go to the drawer.
6. Put the spatula in the drawer.""")
A("reasoning_first", "810052", 1, """Reasoning: the CD is on the desk and the desk lamp is the light source.

Steps:
1. Go to the desk.
2. Pick up the CD.
3. Go to the desk lamp.
4. Turn on the desk lamp.""")
A("reasoning_first", "980666", 2, """The fork is in the sink, and the cup (the martini glass) is nearby. I need to put
the fork in the cup and then bring the cup to the table.

1. Go to the sink.
2. Pick up the fork.
3. Go to the cup.
4. Put the fork in the cup.
5. Pick up the cup.
6. Go to the dining table.
7. Put the cup on the dining table.""")
A("reasoning_first", "000147", 2, """<think>The goal wants a heated apple slice on the table. I need a knife first.</think>
1. Go to the countertop.
2. Pick up the knife.
3. Go to the apple.
4. Slice the apple.
5. Go to the dining table.
6. Put the knife on the dining table.
7. Go to the dining table.
8. Pick up the apple.
9. Go to the microwave.
10. Heat the apple.
11. Go to the dining table.
12. Put the apple on the dining table.""")
A("reasoning_first", "273910", 0, """Thought: The egg must be rinsed in the sink before it goes in the microwave.
Answer:
1. Go to the countertop.
2. Pick up the egg.
3. Go to the sink basin.
4. Clean the egg.
5. Go to the microwave.
6. Put the egg in the microwave.""")


# ---- many further ways, one or two answers each (written after the styles above, to test the reader on new wording) --
A("mixed", "706186", 0, """Here's a simple plan for the robot:

1. Walk over to the counter top where the spray bottle is.
2. Grab the spray bottle.
3. Carry it to the toilet.
4. Place it on top of the toilet tank.

That should accomplish the goal!""")
A("mixed", "548273", 1, """Of course. To inspect the keys near a lit lamp:
1. Navigate to the dresser
2. Take the key chain
3. Navigate to the desk lamp
4. Switch the desk lamp on""")
A("mixed", "980666", 2, """```json
{
  "plan": [
    {"action": "navigate", "target": "sink basin"},
    {"action": "pick_up", "target": "fork"},
    {"action": "navigate", "target": "cup"},
    {"action": "put", "target": "fork", "location": "cup"},
    {"action": "pick_up", "target": "cup"},
    {"action": "navigate", "target": "dining table"},
    {"action": "put", "target": "cup", "location": "dining table"}
  ]
}
```""")
A("mixed", "953970", 0, "The robot should first go to the armchair and pick up the laptop. Then it should walk to the floor lamp and turn it off.")
A("mixed", "229696", 2, """- Go to the sofa
- Pick up the cardboard box
- Go to the dresser
- Put the box on the dresser""")
A("mixed", "512424", 0, "GotoLocation('Shelf'), PickupObject('Plate'), GotoLocation('Fridge'), CoolObject('Plate'), GotoLocation('Cabinet'), PutObject('Plate', 'Cabinet')")
A("mixed", "412044", 0, """1. Walk to the dining table.
2. Pick up the bottle of wine.
3. Walk to the fridge.
4. Put the wine bottle in the fridge to chill it.
5. Walk back to the dining table.
6. Place the bottle on the table.""")
A("mixed", "511866", 2, """1. Go to the counter and grab the butter knife.
2. Go to the sink and wash the knife.
3. Go to the drawer and put the knife inside.""")
A("mixed", "920681", 0, """go to bed 1
take book 1 from bed 1
go to desk 1
move book 1 to desk 1
go to bed 1
take book 2 from bed 1
go to desk 1
move book 2 to desk 1""")
A("mixed", "335717", 2, """**High-level plan**

1. **Navigate** to the **coffee machine**.
2. **Pick up** the **mug**.
3. **Navigate** to the **microwave**.
4. **Heat** the **mug**.
5. **Navigate** to the **cabinet**.
6. **Put** the **mug** in the **cabinet**.""")
A("mixed", "143408", 0, """[("GotoLocation", "DiningTable"), ("PickupObject", "Ladle"), ("GotoLocation", "Plate"), ("PutObject", "Ladle", "Plate"), ("PickupObject", "Plate"), ("GotoLocation", "CounterTop"), ("PutObject", "Plate", "CounterTop")]""")
A("mixed", "482365", 0, "Go to the sofa and pick up the keys. Go to the shelf and put them there. Go to the armchair and pick up the other keys. Go back to the shelf and put them on it.")
A("mixed", "246067", 2, """1. GotoLocation(DiningTable)
2. PickupObject(Tomato)
3. GotoLocation(SinkBasin)
4. PutObject(Tomato, SinkBasin)
5. PickupObject(Knife)
6. SliceObject(Tomato, Knife)
7. PutObject(Knife, SinkBasin)
8. PickupObject(Tomato)
9. CleanObject(Knife)
10. GotoLocation(Microwave)
11. PutObject(Tomato, Microwave)""")
A("mixed", "000147", 1, """1. Go to the counter top.
2. Pick up the knife from the counter.
3. Go to the apple.
4. Slice it.
5. Go to the dining table.
6. Put the knife down.
7. Go to the dining table.
8. Pick up a slice of the apple.
9. Go to the microwave.
10. Heat the apple slice.
11. Go to the dining table.
12. Put the heated slice on the table.""")
A("mixed", "563086", 0, """* Navigate to countertop
* Pickup saltshaker
* Navigate to cabinet
* Put saltshaker in cabinet""")
A("mixed", "527010", 2, """[
 {"step": "GotoLocation", "object": "Toilet"},
 {"step": "PickupObject", "object": "ToiletPaper"},
 {"step": "GotoLocation", "object": "Cabinet"},
 {"step": "PutObject", "object": "ToiletPaper", "receptacle": "Cabinet"},
 {"step": "GotoLocation", "object": "ToiletPaperHanger"},
 {"step": "PickupObject", "object": "ToiletPaper"},
 {"step": "GotoLocation", "object": "Cabinet"},
 {"step": "PutObject", "object": "ToiletPaper", "receptacle": "Cabinet"}
]""")
A("mixed", "749030", 0, """Sure thing! Plan:
1. Go to the sink.
2. Take the apple out of the sink.
3. Go to the microwave.
4. Open the microwave, put the apple inside, close it and heat it.
5. Go to the sink.
6. Put the apple back in the sink.
Done!""")
A("mixed", "648218", 1, "Walk to the counter. Pick up the egg. Walk to the fridge. Cool the egg. Walk to the sink. Put the egg in the sink.")
A("mixed", "171346", 2, """1. Find the lettuce on the countertop.
2. Pick up the lettuce.
3. Go to the refrigerator.
4. Chill the lettuce.
5. Go to the sink.
6. Put the lettuce in the sink.""")
A("mixed", "222432", 1, """> go to countertop 1
> take spatula 1 from countertop 1
> go to sinkbasin 1
> clean spatula 1 with sinkbasin 1
> go to drawer 1
> open drawer 1
> put spatula 1 in/on drawer 1""")
A("mixed", "908074", 0, """Plan:
- **Step 1**: Go to the countertop.
- **Step 2**: Pick up the butter knife.
- **Step 3**: Go to the pan.
- **Step 4**: Put the butter knife in the pan.
- **Step 5**: Pick up the pan.
- **Step 6**: Go to the sink.
- **Step 7**: Put the pan in the sink.""")
A("mixed", "425142", 0, """{"actions": [["GotoLocation", "countertop"], ["PickupObject", "egg"], ["GotoLocation", "microwave"], ["HeatObject", "egg"], ["GotoLocation", "garbagecan"], ["PutObject", "egg", "garbagecan"]]}""")
A("mixed", "460615", 1, """1. Go to the sink basin.
2. Pick up the bottle.
3. Go to the plate.
4. Put the bottle on the plate.
5. Pick up the plate.
6. Go to the sink basin.
7. Put the plate in the sink basin.""")
A("mixed", "810052", 0, """To examine a CD with a lamp, the robot would:
1. Go to the desk.
2. Pick up the CD.
3. Go to the desk lamp.
4. Turn on the desk lamp and look at the CD.""")
A("mixed", "796540", 2, """1. Go to the countertop
2. Pick up a soap bar
3. Go to the cabinet under the sink
4. Put the soap bar inside the cabinet
5. Go to the sink
6. Pick up the other soap bar
7. Go back to the cabinet
8. Put it in the cabinet""")
A("mixed", "479585", 1, "1. goto(sofa)\n2. pickup(creditcard)\n3. goto(floorlamp)\n4. toggle(floorlamp)")
A("mixed", "273910", 1, "Go to the countertop and pick up the egg. Then go to the sink and rinse the egg. Finally, go to the microwave and place the egg in it.")
A("mixed", "433487", 0, """1. Go to the shelf.
2. Take the mug from the shelf.
3. Go to the desk.
4. Put the mug on the desk.""")
A("mixed", "706186", 1, """1. Approach the countertop.
2. Retrieve the spray bottle.
3. Approach the toilet.
4. Deposit the spray bottle on the toilet.""")
A("mixed", "512424", 2, "Get the plate from the shelf, chill it in the fridge, and then put it in a cabinet.")
A("mixed", "229696", 0, """1. Move to the sofa.
2. Lift the box.
3. Move to the dresser.
4. Lower the box onto the dresser.""")
A("mixed", "548273", 0, """{"plan": ["GotoLocation(dresser)", "PickupObject(keychain)", "GotoLocation(desklamp)", "ToggleObject(desklamp)"]}""")
A("mixed", "749030", 1, """["Go to the sink basin", "Pick up the apple", "Go to the microwave", "Heat the apple", "Go to the sink basin", "Put the apple in the sink basin"]""")
A("mixed", "412044", 2, """## Plan
1. `GotoLocation(DiningTable)`
2. `PickupObject(WineBottle)`
3. `GotoLocation(Fridge)`
4. `CoolObject(WineBottle)`
5. `GotoLocation(DiningTable)`
6. `PutObject(WineBottle, DiningTable)`""")
A("mixed", "953970", 1, """1. Go to the arm chair.
2. Grab the laptop off the chair.
3. Go over to the lamp.
4. Turn the lamp off.""")
A("mixed", "920681", 2, """1. Head to the bed.
2. Pick up one of the books.
3. Head to the desk.
4. Place the book on the desk.
5. Head back to the bed.
6. Pick up the second book.
7. Head to the desk.
8. Place the second book on the desk.""")
A("mixed", "000147", 0, """1. Go to the counter.
2. Pick up the knife.
3. Go to the apple.
4. Cut the apple.
5. Go to the table.
6. Place the knife on the table.
7. Go to the table.
8. Grab a piece of the apple.
9. Go to the microwave.
10. Cook the apple piece in the microwave.
11. Go to the table.
12. Set the apple piece down on the table.""")
A("mixed", "908074", 1, "Go to the counter, pick up the butter knife, go to the pan, put the knife in the pan, pick the pan up, go to the sink, and put the pan in the sink.")
A("mixed", "648218", 2, """1. Navigate to the counter top.
2. Pick up the egg.
3. Navigate to the fridge.
4. Refrigerate the egg.
5. Navigate to the sink basin.
6. Put down the egg in the sink basin.""")
A("mixed", "527010", 0, """1. Go to the toilet.
2. Pick up the roll of toilet paper.
3. Go to the cabinet below the sink.
4. Put the roll in the cabinet.
5. Go to the toilet paper holder.
6. Pick up the toilet paper roll.
7. Go back to the cabinet.
8. Put the toilet paper roll in the cabinet.""")
A("mixed", "563086", 0, """| Step | Action | Object | Receptacle |
|------|--------|--------|------------|
| 1 | GotoLocation | countertop | |
| 2 | PickupObject | saltshaker | |
| 3 | GotoLocation | cabinet | |
| 4 | PutObject | saltshaker | cabinet |""")
A("mixed", "706186", 2, "GotoLocation(countertop) -> PickupObject(spraybottle) -> GotoLocation(toilet) -> PutObject(spraybottle, toilet)")
A("mixed", "229696", 1, """Step 1 - Action: GotoLocation, Target: sofa
Step 2 - Action: PickupObject, Target: box
Step 3 - Action: GotoLocation, Target: dresser
Step 4 - Action: PutObject, Target: box, Receptacle: dresser""")
A("mixed", "512424", 1, """plan:
  - action: GotoLocation
    object: shelf
  - action: PickupObject
    object: plate
  - action: GotoLocation
    object: fridge
  - action: CoolObject
    object: plate
  - action: GotoLocation
    object: cabinet
  - action: PutObject
    object: plate
    receptacle: cabinet""")
A("mixed", "171346", 0, "go to the countertop then pick up the lettuce then go to the fridge then cool the lettuce then go to the sink then put the lettuce in the sink")
A("mixed", "810052", 2, """Here's the plan 🤖:
1️⃣ Go to the desk
2️⃣ Pick up the CD
3️⃣ Go to the desk lamp
4️⃣ Turn on the desk lamp 💡""")
A("mixed", "433487", 2, """I will:
- go to the shelf,
- take the mug,
- go to the desk,
- and put the mug on the desk.""")
A("mixed", "749030", 2, "Go to the sink; pick up the apple; go to the microwave; heat the apple; go to the sink; put the apple in the sink.")
A("mixed", "648218", 0, "(1) Go to the counter. (2) Pick up the egg. (3) Go to the fridge. (4) Chill the egg. (5) Go to the sink. (6) Place the egg in the sink.")
A("mixed", "222432", 2, "1. Go to the countertop 2. Pick up the spatula 3. Go to the sink 4. Clean the spatula 5. Go to the drawer 6. Put the spatula in the drawer")
A("mixed", "425142", 2, "[{'action': 'GotoLocation', 'object': 'countertop'}, {'action': 'PickupObject', 'object': 'egg'}, {'action': 'GotoLocation', 'object': 'microwave'}, {'action': 'HeatObject', 'object': 'egg'}, {'action': 'GotoLocation', 'object': 'garbagecan'}, {'action': 'PutObject', 'object': 'egg', 'receptacle': 'garbagecan'}]")
A("mixed", "920681", 1, """1. GO TO THE BED
2. PICK UP THE BOOK
3. GO TO THE DESK
4. PUT THE BOOK ON THE DESK
5. GO TO THE BED
6. PICK UP THE BOOK
7. GO TO THE DESK
8. PUT THE BOOK ON THE DESK""")
A("mixed", "335717", 1, """1. Go to the coffee machine (the mug is sitting under it).
2. Pick up the mug.
3. Go to the microwave.
4. Heat the mug (about 30 seconds should do).
5. Go to the cabinet.
6. Put the mug in the cabinet and close the door.""")
A("mixed", "482365", 1, """1. Go to the sofa, because one set of keys is there.
2. Pick up the keys.
3. Go to the shelf.
4. Put the keys on the shelf.
5. Go to the armchair, where the second set is.
6. Pick up the keys.
7. Go to the shelf.
8. Put the keys on the shelf.""")
A("mixed", "460615", 0, "Go to the sink basin and pick up the glass bottle. Walk to the plate and put the bottle on it. Then pick up the plate and bring it to the sink basin, and put it in the sink basin.")
A("mixed", "479585", 2, """go to sofa 1
take creditcard 1 from sofa 1
go to floorlamp 1
use floorlamp 1""")
A("mixed", "980666", 0, """go to sinkbasin 1
take fork 1 from sinkbasin 1
go to cup 1
put fork 1 in/on cup 1
take cup 1
go to diningtable 1
put cup 1 in/on diningtable 1""")
A("mixed", "273910", 0, "gotolocation(countertop)\npickupobject(egg)\ngotolocation(sinkbasin)\ncleanobject(egg)\ngotolocation(microwave)\nputobject(egg, microwave)")
A("mixed", "425142", 0, """1. Go to the counter.
2. Pick up the egg.
3. Go to the microwave.
4. Put the egg in the microwave.
5. Turn on the microwave.
6. Take the egg out of the microwave.
7. Go to the garbage can.
8. Put the egg in the garbage can.""")
A("mixed", "412044", 2, """1. Go to the dining table.
2. Pick up the wine bottle.
3. Go to the fridge.
4. Cool the wine bottle in the fridge.
5. Take the wine bottle out.
6. Go to the dining table.
7. Put the wine bottle on the dining table.""")
A("mixed", "512424", 0, """To put a chilled plate in a cabinet, the robot can follow this plan:

1. **Navigate to the shelf**: Locate the plate on the shelf.
2. **Pick up the plate**: Grasp the plate securely.
3. **Navigate to the fridge**: Move to the refrigerator.
4. **Cool the plate**: Place the plate in the fridge to chill it, then take it out.
5. **Navigate to the cabinet**: Go to a kitchen cabinet.
6. **Put the plate in the cabinet**: Place the chilled plate inside the cabinet.

This sequence ensures the plate is chilled before it is stored.""")
A("mixed", "706186", 1, """Here's a step-by-step plan:

1. **GotoLocation(countertop)** – The spray bottle is on the countertop.
2. **PickupObject(spraybottle)** – Grab the spray bottle.
3. **GotoLocation(toilet)** – Walk over to the toilet.
4. **PutObject(spraybottle, toilet)** – Place the spray bottle on top of the toilet tank.""")
A("mixed", "563086", 1, """Plan:
0. GotoLocation(countertop)
1. PickupObject(saltshaker)
2. GotoLocation(cabinet)
3. PutObject(saltshaker, cabinet)
Explanation: The salt shaker is on the countertop, so the robot goes there first, picks it up, and places it in the cabinet.""")
A("mixed", "749030", 2, """```json
{
  "plan": [
    {"action": "GotoLocation", "target": "sinkbasin"},
    {"action": "PickupObject", "target": "apple"},
    {"action": "GotoLocation", "target": "microwave"},
    {"action": "HeatObject", "target": "apple"},
    {"action": "GotoLocation", "target": "sinkbasin"},
    {"action": "PutObject", "target": "apple", "receptacle": "sinkbasin"}
  ]
}
```""")
A("mixed", "920681", 2, """Sure! Here is a plan to put two books on the desk:

1. Go to the bed.
2. Pick up the first book.
3. Go to the desk.
4. Place the book on the desk.
5. Return to the bed.
6. Pick up the second book.
7. Go back to the desk.
8. Place the second book on the desk next to the first one.""")
A("mixed", "548273", 0, """1. Walk to the dresser where the keys are located.
2. Pick up the keys from the dresser.
3. Walk to the desk lamp, which is also on the dresser.
4. Turn on the desk lamp.
5. Examine the keys under the light of the lamp.""")
A("mixed", "273910", 2, """1. Go to the countertop and pick up the egg.
2. Take the egg to the sink and rinse it under the faucet.
3. Bring the clean egg to the microwave.
4. Open the microwave, place the egg inside, and close the door.""")
A("mixed", "425142", 1, """1. Navigate to the counter.
2. Pick up the egg.
3. Navigate to the microwave.
4. Heat the egg in the microwave.
5. Navigate to the trash bin.
6. Dispose of the heated egg in the trash bin.""")
A("mixed", "460615", 1, """1. Go to the sink.
2. Pick up the bottle from the sink.
3. Go to the plate.
4. Place the bottle on the plate.
5. Pick up the plate (with the bottle on it).
6. Carry the plate back to the sink.
7. Put the plate in the sink.""")
A("mixed", "000147", 0, """1. GotoLocation(countertop)
2. PickupObject(knife)
3. GotoLocation(apple)
4. SliceObject(apple)
5. GotoLocation(diningtable)
6. PutObject(knife, diningtable)
7. GotoLocation(diningtable)
8. PickupObject(apple)
9. GotoLocation(microwave)
10. HeatObject(apple)
11. GotoLocation(diningtable)
12. PutObject(apple, diningtable)""")
A("mixed", "482365", 0, """- Step 1: Go to the sofa and pick up the first set of keys.
- Step 2: Go to the shelf and place the keys on it.
- Step 3: Go to the armchair and pick up the second set of keys.
- Step 4: Return to the shelf and place those keys there as well.""")
A("mixed", "648218", 1, """First I will go to the countertop and grab the egg. Then I'll walk over to the fridge and cool the egg. Finally I'll go to the sink and put the egg in it.""")
A("mixed", "222432", 0, """Step-by-step plan:
1) Go to countertop
2) Pick up spatula
3) Go to sink basin
4) Clean spatula
5) Go to drawer
6) Put spatula in drawer""")
A("mixed", "908074", 2, """1. Go to the countertop.
2. Pick up the butter knife.
3. Go to the pan.
4. Put the butter knife into the pan.
5. Pick up the pan with the knife in it.
6. Go to the sink.
7. Put the pan into the sink.""")
A("mixed", "810052", 1, """1. Approach the desk.
2. Grab the CD.
3. Approach the desk lamp.
4. Switch on the desk lamp.
5. Look at the CD under the lamp's light.""")
A("mixed", "796540", 0, """To move two bars of soap to the cabinet:
1. go to the countertop
2. pick up a bar of soap
3. go to the cabinet
4. put the soap in the cabinet
5. go to the sink
6. pick up the other bar of soap
7. go to the cabinet
8. put it in the cabinet""")
A("mixed", "171346", 2, """Plan: GotoLocation(countertop), PickupObject(lettuce), GotoLocation(fridge), CoolObject(lettuce), GotoLocation(sinkbasin), PutObject(lettuce, sinkbasin)""")
A("mixed", "433487", 0, """Here's how to do it:
- Head to the shelf.
- Grab the mug off the shelf.
- Head to the desk.
- Set the mug on the desk.
Done!""")
A("mixed", "246067", 1, """1. Go to the dining table.
2. Pick up the tomato.
3. Go to the sink.
4. Put the tomato in the sink.
5. Pick up the knife.
6. Slice the tomato.
7. Put the knife in the sink.
8. Pick up a tomato slice.
9. Clean the knife.
10. Go to the microwave.
11. Put the tomato slice in the microwave.""")
A("mixed", "143408", 2, """I'll put a plate with a ladle on the counter:
1. Go to the dining table
2. Grab the ladle
3. Go to the plate
4. Put the ladle on the plate
5. Pick up the plate
6. Go to the counter
7. Put down the plate on the counter""")
