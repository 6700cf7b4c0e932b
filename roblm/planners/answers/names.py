"""Names as models write them ("the sink", "a set of keys", "Counter Top", `Apple|+01.20|...`, "apple 1") resolved
to the ALFRED type of the sample's scene first, the domain's next; a name that fits none stays as written."""
from __future__ import annotations

import re

from roblm.dataset.samples import scene_words

# Everyday names -> ALFRED types, in order of preference: the first the scene has wins, then the first the domain has
SYNONYMS = {
    "sink": ("sinkbasin", "sink"), "basin": ("sinkbasin",), "sinkbasin": ("sinkbasin",),
    "lamp": ("desklamp", "floorlamp", "lamp"), "light": ("desklamp", "floorlamp", "lamp"),
    "tablelamp": ("desklamp",), "readinglamp": ("desklamp",), "standinglamp": ("floorlamp",),
    "knife": ("knife", "butterknife"), "table": ("diningtable", "sidetable", "coffeetable", "desk"),
    "kitchentable": ("diningtable",), "diningroomtable": ("diningtable",), "nightstand": ("sidetable",),
    "bedsidetable": ("sidetable",), "endtable": ("sidetable",), "nighttable": ("sidetable",),
    "counter": ("countertop",), "kitchencounter": ("countertop",), "worktop": ("countertop",),
    "refrigerator": ("fridge",), "freezer": ("fridge",), "icebox": ("fridge",),
    "microwaveoven": ("microwave",), "oven": ("microwave", "stoveburner"),
    "stove": ("stoveburner",), "burner": ("stoveburner",), "stovetop": ("stoveburner",), "cooktop": ("stoveburner",),
    "trash": ("garbagecan",), "garbage": ("garbagecan",), "trashcan": ("garbagecan",), "trashbin": ("garbagecan",),
    "bin": ("garbagecan",), "wastebasket": ("garbagecan",), "wastebin": ("garbagecan",), "dustbin": ("garbagecan",),
    "rubbishbin": ("garbagecan",), "garbagebin": ("garbagecan",),
    "keys": ("keychain",), "key": ("keychain",), "keyring": ("keychain",), "keychains": ("keychain",),
    "phone": ("cellphone",), "mobile": ("cellphone",), "smartphone": ("cellphone",), "mobilephone": ("cellphone",),
    "remote": ("remotecontrol",), "tvremote": ("remotecontrol",), "tv": ("television",),
    "couch": ("sofa",), "plant": ("houseplant",), "pottedplant": ("houseplant",),
    "computer": ("laptop",), "notebook": ("laptop", "book"), "textbook": ("book",), "novel": ("book",),
    "card": ("creditcard",), "disc": ("cd",), "disk": ("cd",), "dvd": ("cd",), "compactdisc": ("cd",),
    "salt": ("saltshaker",), "pepper": ("peppershaker",), "coffeemaker": ("coffeemachine",),
    "bottle": ("winebottle", "glassbottle", "spraybottle", "soapbottle"), "wine": ("winebottle",),
    "soap": ("soapbar", "soapbottle"), "barofsoap": ("soapbar",), "soapbars": ("soapbar",),
    "sponge": ("dishsponge",), "cupboard": ("cabinet",), "cupboards": ("cabinet",), "clock": ("alarmclock",),
    "alarm": ("alarmclock",), "bat": ("baseballbat",), "racket": ("tennisracket",), "racquet": ("tennisracket",),
    "teddy": ("teddybear",), "bear": ("teddybear",), "tissues": ("tissuebox",), "tissue": ("tissuebox",),
    "papertowel": ("papertowelroll",), "papertowels": ("papertowelroll",), "toiletroll": ("toiletpaper",),
    "toiletpaperroll": ("toiletpaper",), "toiletpaperholder": ("toiletpaperhanger",),
    "toiletrollholder": ("toiletpaperhanger",), "hamper": ("laundryhamper",), "rag": ("cloth",),
    "fryingpan": ("pan",), "skillet": ("pan",), "saucepan": ("pot",), "teakettle": ("kettle",),
    "figurine": ("statue",), "sculpture": ("statue",), "faucet": ("faucet",), "tap": ("faucet",),
    "bookshelf": ("shelf",), "shelves": ("shelf",), "chestofdrawers": ("dresser",), "tvstand": ("tvstand",),
    "glass": ("cup",), "wineglass": ("cup",), "coffeecup": ("mug", "cup"), "coffeemug": ("mug",),
    "spraycleaner": ("spraybottle",), "cleaningspray": ("spraybottle",), "towelrack": ("towelholder",),
    "potatoes": ("potato",), "tomatoes": ("tomato",), "knives": ("knife",), "shelving": ("shelf",),
}
STOP = frozenset("""the a an of to in into on onto at from with and it its that this then next now first firstly
finally up back over inside top near by out off some any another other second both two one piece pieces your my
sliced slices slice chilled cooled cold heated hot warm warmed clean cleaned rinsed washed dirty wet fresh empty
lit whole half small large big little""".split())
PRONOUNS = frozenset("it them this that one itself these those".split())
_ID = re.compile(r"\b([A-Za-z]+)\|[-+0-9.|A-Za-z_]*")        # THOR objectIds: Apple|+01.20|+00.90|-00.35
_CAMEL = re.compile(r"(?<=[a-z])(?=[A-Z])")


def words_of(text: str) -> list[str]:
    """Lower-case words of a name or phrase: CamelCase and snake_case split, ids and instance numbers dropped."""
    text = _ID.sub(r"\1", text)
    return re.findall(r"[a-z]+", _CAMEL.sub(" ", text).lower())


class Vocabulary:
    """Object words of the domain (every scene's) and of one scene: a word a model writes -> an ALFRED type."""

    def __init__(self, domain: frozenset[str], scene: frozenset[str] | None = None):
        self.domain, self.scene = frozenset(domain), frozenset(scene or ())
        self.known = self.domain | self.scene

    @classmethod
    def for_row(cls, domain: frozenset[str], row: dict) -> "Vocabulary":
        """The domain's words and those of the row's scene (its scene-knowledge context, where it has one)."""
        return cls(domain, scene_words(row) if row.get("context_scene_knowledge_words") else None)

    def name(self, text: str) -> str | None:
        """The type a name (one argument) means; a name that fits none as written, letters only; None if empty."""
        toks = [t for t in words_of(text) if t not in STOP]
        if not toks:
            return None
        return self.phrase(toks) or "".join(toks)

    def phrase(self, toks: list[str], prefer=()) -> str | None:
        """The type a noun phrase names: its longest span that resolves, the rightmost first (English heads come
        last: "coffee mug" is a mug); "bar of soap" as "soap bar"."""
        toks = [t for t in toks if t]
        n = len(toks)
        for size in range(min(n, 4), 0, -1):
            for i in range(n - size, -1, -1):
                w = self.one("".join(toks[i:i + size]), prefer)
                if w:
                    return w
        return None

    def one(self, w: str, prefer=()) -> str | None:
        """A single word (letters only) as a type: itself, a synonym, a plural, or a part of one scene type; where
        the scene has several a word may mean ("the lamp", "the knife"), the one in `prefer` (the object held, the
        place the agent is at)."""
        for cand in (w, w[:-2] if w.endswith("es") else None, w[:-1] if w.endswith("s") else None):
            if not cand:
                continue
            # "the chair" where the agent is at the armchair, "the knife" it holds a butterknife
            hit = next((p for p in prefer if p and len(cand) >= 4 and p != cand and p.endswith(cand) and
                        p in self.known), None)
            if hit:
                return hit
            if cand in SYNONYMS:
                hit = next((t for t in SYNONYMS[cand] if t in prefer and t in self.known), None)
                if hit:
                    return hit
                for pool in (self.scene, self.domain):
                    hit = next((t for t in SYNONYMS[cand] if t in pool), None)
                    if hit:
                        return hit
            if cand in self.known:
                return cand
        # a part of a type's word ("shaker" for saltshaker): only where it names one type of this scene
        if len(w) >= 4 and self.scene:
            hits = sorted(s for s in self.scene if s != w and (s.startswith(w) or s.endswith(w)))
            if len(hits) == 1:
                return hits[0]
        return None
