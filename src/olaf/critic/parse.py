"""A reader of people's words: a clause-level parser of corrections into an :class:`Intent`.

People do not say "move left" the way a grammar would. They type in a hurry ("lfet a bit",
"grabit"), speak with fillers and restarts ("um go go left"), say how far off the robot is rather
than where to go ("you're too far left" means *right*), contrast what it did with what it should
have done ("you went left, I wanted right"), change their minds ("up, no wait, down"), let a verb
carry the direction ("lift it", "retreat") or the gripper ("clamp", "don't let go"), and name a
thing as the goal ("reach for the needle"). This parser handles those classes by construction:

1. **normalise**: lower case, spoken fillers and immediate repetitions dropped, shorthands
   expanded ("cw", "fwd", "ur", "n"), and each unknown word corrected to the nearest word the
   parser knows or a common English word (Damerau-Levenshtein, at most one edit for short words,
   two for long ones; a word that splits into two known words is split: "grabit");
2. **clauses**: split at punctuation and conjunctions; a clause after a self-correction marker
   ("no wait", "I mean", "sorry", "I wanted", "instead") overrides what came before it; a clause
   that describes the robot ("you're ...", "you went ...") states its error, so a direction in it
   asks for the opposite, and a gripper verb in it is not a command;
3. **motion**: direction phrases, direction-bearing verbs, relative phrases ("too far X", "X of
   the can", "the can is to your X"), negated directions dropped, goals ("go to the can"), and
   "stay" phrases that ask for no motion; a direction wins over a goal (the label convention);
4. **gripper**: close / open verbs, each flipped by a negation just before it ("don't let go" is
   close, "stop squeezing" is open); the last command wins.

It reads only the words and the scene's object names. Where it finds nothing at all, it says so
(``found`` False), and the combined reader (:class:`olaf.critic.embedded.EmbeddedReader`) asks the
language model's heads instead.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from functools import lru_cache

from olaf.critic.intent import Intent
from olaf.critic.scene import Scene

OPPOSITE = {"forward": "backward", "backward": "forward", "left": "right", "right": "left", "up": "down",
            "down": "up", "rotate_cw": "rotate_ccw", "rotate_ccw": "rotate_cw"}

# Shorthands and spoken forms, replaced word for word before anything else.
SHORTHANDS = {
    "cw": "clockwise", "ccw": "counterclockwise", "anticlockwise": "counterclockwise",
    "anti-clockwise": "counterclockwise", "counter-clockwise": "counterclockwise", "fwd": "forward",
    "fwds": "forward", "bwd": "backward", "bkwd": "backward", "bck": "back", "lft": "left", "rt": "right",
    "rgt": "right", "dn": "down", "n": "and", "&": "and", "w": "with", "w/": "with", "u": "you", "r": "are",
    "lil": "little", "abit": "a bit", "alil": "a little", "tad": "bit", "smidge": "bit",
    "dont": "don't", "doesnt": "doesn't", "didnt": "didn't", "cant": "can't", "wont": "won't", "youre": "you're",
    "youve": "you've", "thats": "that's", "theres": "there's", "im": "i'm", "ive": "i've", "ya": "you",
    "gonna": "going to", "wanna": "want to", "gotta": "have to", "pls": "please", "plz": "please",
    "thx": "thanks", "rite": "right", "write": "right", "foreword": "forward", "clothes": "close", "wright": "right",
    "rihgt": "right", "teh": "the", "hte": "the", "ok": "okay", "k": "okay", "lwo": "low",
    "uo": "up",
    "upwards": "upward", "downwards": "downward", "forwards": "forward", "backwards": "backward",
    "leftwards": "left", "rightwards": "right", "leftward": "left", "rightward": "right",
    "towards": "toward", "infront": "in front", "ontop": "on top", "letgo": "let go", "gripper's": "gripper",
}
FILLERS = {"um", "umm", "uh", "uhh", "uhm", "er", "erm", "hmm", "hm", "like", "okay", "alright", "yeah", "yep",
           "hey", "please", "just", "well", "oh", "ugh", "whoa", "oops", "now", "thanks", "robot", "buddy",
           "dude", "man", "sir", "kindly", "basically"}
TWO_WORD_FILLERS = (("you", "know"), ("i", "guess"), ("i", "think"), ("sort", "of"), ("kind", "of"),
                    ("all", "right"))

DIRECTION_WORDS = {"left", "right", "up", "down", "forward", "backward", "back", "higher", "lower", "clockwise",
                   "counterclockwise", "ahead"}
# Direction phrases (token tuples) -> motion. Longest first when matched.
DIRECTION_PHRASES: dict[str, list[str]] = {
    "forward": ["forward", "ahead", "away from you", "away from yourself", "away from your base",
                "away from the base", "further out", "farther out", "out further", "out farther", "further away",
                "farther away", "further from your base", "farther from your base", "outward", "outwards",
                "to the front", "toward the front", "further forward", "reach out", "reach further",
                "reach farther", "extend", "advance", "push out", "stretch out", "for word"],
    "backward": ["backward", "back", "toward you", "toward yourself", "toward your base", "toward the base",
                 "closer to you", "closer to yourself", "closer to your base", "closer to the base", "in toward you",
                 "inward", "inwards", "retreat", "withdraw", "retract", "back off", "back up", "pull back",
                 "draw back", "reverse", "back word", "nearer to you", "nearer your base", "closer in", "in closer",
                 "pull in", "bring it in", "come in"],
    "left": ["left", "leftward", "port"],
    "right": ["right", "rightward", "starboard"],
    "up": ["up", "upward", "higher", "raise", "lift", "elevate", "hoist", "rise", "climb", "ascend", "heighten",
           "skyward", "toward the ceiling", "toward the sky", "go up", "pick it up", "more height", "some height",
           "gain height", "get height", "shallower"],
    "down": ["down", "downward", "lower", "descend", "sink", "dip", "drop down", "come down", "toward the table",
             "toward the floor", "set it down", "put it down", "deeper", "duck"],
    "rotate_cw": ["clockwise", "with the clock"],
    "rotate_ccw": ["counterclockwise", "counter clockwise", "anti clockwise", "against the clock"],
}
ROTATE_WORDS = {"rotate", "rotating", "rotation", "turn", "turning", "twist", "twisting", "spin", "spinning",
                "swivel", "pivot", "revolve", "twirl", "align", "realign", "straighten", "angle", "orient",
                "reorient", "crooked", "tilted", "skewed", "askew", "misaligned", "wrist", "orientation", "oriented",
                "angled", "yaw", "twisted", "rotated", "turned", "spun"}
ALIGN_PHRASES = ("line up", "lines up", "lined up", "lining up", "square up", "square it up")
# "right" and "back" that are not directions
RIGHT_NOT_DIRECTION_AFTER = {"over", "there", "here", "now", "at", "on", "onto", "next", "above", "below", "where",
                             "in", "into", "by", "beside", "under", "behind", "before", "after", "this", "that",
                             "the", "it", "away", "then", "against", "up", "down", "inside", "around",
                             "between", "near", "underneath", "position", "spot", "place", "angle", "way"}
RIGHT_NOT_DIRECTION_BEFORE = {"all", "that's", "is", "you're", "are", "it's", "looks", "look", "not", "that", "feel",
                              "feels", "seem", "seems", "quite", "exactly", "just"}
NOT_UP_BEFORE = {"open", "line", "lines", "lined", "lining", "end", "ends", "speed", "hurry", "tighten", "close",
                 "clamp", "sit", "stand", "square", "pick", "back", "messed", "mess", "screwed", "line's"}
NOT_DOWN_BEFORE = {"slow", "calm", "settle", "set", "put", "drop", "come", "clamp", "clamps", "shut", "close", "bear",
                   "hunker", "tamp", "tone", "cool", "narrow", "write", "jot"}
STAY_PHRASES = ["stay", "stay there", "stay put", "stop there", "stop right there", "stop moving", "freeze",
                "hold still", "hold it there", "hold position", "hold your position", "hold that position",
                "keep still", "don't move", "do not move", "no more moving", "stop where you are", "remain",
                "stay still", "right there is good", "that's good", "that's the spot", "good spot", "stand still",
                "wait there", "hold it right there", "stop right here", "stay right there", "don't budge",
                "not move", "stop", "halt"]
GOAL_VERBS = {"go", "head", "move", "come", "get", "reach", "approach", "travel", "bring", "take", "carry", "return",
              "aim", "make", "fetch", "find", "steer", "slide", "shift", "navigate", "proceed", "drive", "position",
              "hover", "swing", "over", "back", "closer", "nearer"}
GOAL_PREPOSITIONS = {"to", "toward", "for", "over", "above", "onto", "at", "near", "nearer", "closer", "by", "get",
                     "fetch", "find", "approach", "reach"}
CLOSE_WORDS = ["close", "closing", "closes", "grab", "grabbing", "grasp", "grasping", "grip", "gripping", "pinch",
               "pinching", "clamp", "clamping", "clench", "squeeze", "squeezing", "shut", "seize", "catch",
               "take hold", "hold on", "hold onto", "hold it", "holding", "hold the", "hold tight", "hold firm",
               "tighten", "clutch", "snatch", "nab", "pick it", "grab it", "keep hold", "firm grip", "hang on",
               "hang onto", "hold", "grabbed", "clasp", "keep it in your hand", "keep your grip", "closed",
               "snap shut", "close up", "clamp down", "gripped"]
OPEN_WORDS = ["open", "opening", "release", "releasing", "let go", "let it go", "let it drop", "let it fall",
              "drop it", "drop the", "drop", "loosen", "unclamp", "ungrip", "unclench", "free it", "spread",
              "widen", "relax your", "let loose", "unhand", "ease off", "let that go", "let the", "letting go",
              "loosen your grip", "loosen the grip", "relax your grip", "release your grip", "release the grip",
              "fingers apart", "apart", "uncurl", "unfold", "part the fingers", "lose the grip", "free the",
              "let it", "let that thing go", "opened"]
NEGATIONS = {"don't", "do", "not", "never", "no", "stop", "quit", "without", "avoid", "cease", "doesn't", "didn't",
             "can't", "won't", "shouldn't", "mustn't", "nor", "dont"}
# what marks a clause that overrides the ones before it
CORRECTION_MARKERS = [("no", "wait"), ("wait",), ("i", "mean"), ("i", "meant"), ("sorry",), ("actually",),
                      ("instead",), ("rather",), ("i", "wanted"), ("i", "want"), ("i", "needed"), ("i", "need"),
                      ("i", "said"), ("should", "be"), ("should", "have"), ("supposed", "to"), ("correction",),
                      ("scratch", "that"), ("oops",), ("no",), ("nope",), ("other", "way"), ("opposite",)]
PURPOSE_MARKERS = {"so", "until", "till", "to", "before", "because", "since", "then", "after", "while", "once",
                   "and", "or", "if", "when", "as"}
CONJUNCTIONS = {"but", "and", "then", "so", "because", "since", "until", "till", "while", "instead", "rather",
                "or", "before", "after", "once", "though", "although", "when", "if", "as"}
# a clause that begins with these describes the robot (its error), it is not a request
STATE_OPENERS = [("you're",), ("you", "are"), ("you've",), ("you", "were"), ("you", "went"),
                 ("you", "moved"), ("you", "turned"), ("you", "rotated"), ("you", "pushed"), ("you", "pulled"),
                 ("you", "keep"), ("you", "kept"), ("you", "drifted"), ("you", "overshot"), ("you", "did"),
                 ("you", "got"), ("you", "ended"), ("you", "seem"), ("you", "look"), ("you'll",), ("your", "hand"),
                 ("your", "gripper"), ("your", "arm"), ("your", "fingers"), ("the", "gripper"), ("the", "arm"),
                 ("the", "hand"), ("it's", "too"), ("you", "just"), ("you", "still"), ("you", "slid"),
                 ("you", "dropped"), ("you", "opened"), ("you", "closed"), ("you", "let"), ("you", "swung")]
STATE_ERROR_VERBS = {"went", "moved", "turned", "rotated", "pushed", "pulled", "drifted", "drifting", "overshot",
                     "overshooting", "reaching", "going", "heading", "sliding", "slid", "swung", "veering",
                     "veered", "leaning", "hovering", "sitting", "positioned", "lined", "placed", "off", "too",
                     "way", "a", "bit", "little", "slightly", "still", "at", "on", "in", "over", "aiming", "aimed",
                     "coming", "came", "moving", "are", "were", "is", "be", "been", "ended", "end", "far", "much"}
REQUEST_WORDS = {"need", "needs", "have", "has", "should", "must", "want", "gotta", "got", "try", "please", "go",
                 "move", "come", "shift", "slide", "head"}
TOO = {"too", "overshot", "overshooting", "overshoot", "past", "beyond", "overreaching", "overreached"}
RELATIVE_STATES = {
    # what a description of the robot's position asks for
    ("too", "high"): "down", ("too", "low"): "up", ("too", "far", "out"): "backward", ("too", "close"): "backward",
    ("too", "far", "forward"): "backward", ("too", "far", "back"): "forward", ("too", "far", "up"): "down",
    ("too", "far", "down"): "up", ("scraping",): "up", ("dragging",): "up", ("hitting", "the", "table"): "up",
    ("stopping", "short"): "forward", ("stopped", "short"): "forward", ("short", "of"): "forward",
    ("not", "far", "enough"): "forward", ("falling", "short"): "forward", ("fell", "short"): "forward",
    ("grazing",): "up", ("touching", "the", "table"): "up", ("bumping", "the", "table"): "up",
    ("too", "near"): "backward", ("too", "deep"): "up", ("too", "shallow"): "down",
}

COMMON = set("""a an the it its it's this that these those there here is are was were be been being am do does did
done doing have has had having i me my mine you your yours you're we us our they them their he she him her his
what which who whom whose where when why how all any both each few more most other some such no nor not only own
same so than too very can will just should now and but or if because as until while of at by for with about
against between into through during before after above below to from in out on off over under again further then
once more less bit little lot lots much many way ways tiny slightly really quite pretty also even still almost
already yet ever never always maybe please thanks thank okay good great fine nice bad wrong right left up down
one two three four five six seven eight nine ten first second last next side sides end top bottom front edge
centre center middle spot place position angle hand arm gripper fingers finger claw wrist grip thing object
move moving moved go going gone went come coming came get getting got put putting take taking make making give let
see look looking need needs want wanted try trying keep keeping kept stop stopping start hold holding held carry
carrying bring reach reaching touch push pull set sit place placed line lined slow slowly fast quickly careful
carefully gently hard soft firm firmly tight tightly loose around along across toward away back again sure
still enough exactly directly straight just barely nearly close closer far farther further near nearer inch
inches centimeter centimeters cm mm degree degrees half quarter full whole part bit tad table base floor
ceiling sky robot arm you're don't do not i'm i've that's there's yes no wait sorry mean meant said actually instead
rather other opposite same than again wow oops hey um uh like know guess think sort kind well oh ok said tell told
now soon later time moment second seconds minute gonna wanna gotta lol pls plz thx tho though although however
also plus which whatever something nothing anything everything someone it'd it'll i'd i'll we're they're isn't
aren't wasn't weren't doesn't didn't can't won't shouldn't couldn't wouldn't haven't hasn't hadn't good job done
correct correctly fix mistake oops bigger smaller higher lower more less speed stopping short again already ready
""".split())


# dictionary entries that are, in a correction, far more likely typos of a command word
NOT_WORDS = {"lest", "lef", "rigt", "dow", "ope", "clos", "grap", "rotat", "conter", "lowr", "liftt", "wirst", "relase",
             "opn", "bak", "bakc", "fwrd", "foward", "upp", "dwn", "lefft", "rite"}


@lru_cache(maxsize=1)
def _phrases() -> dict[tuple[str, ...], str]:
    return {tuple(p.split()): m for m, phrases in DIRECTION_PHRASES.items() for p in phrases}


@lru_cache(maxsize=1)
def _longest_first() -> tuple[list, list, list, list]:
    """The phrase tables, longest first (matched that way): directions, relative states,
    correction markers, stay phrases."""
    return (sorted(_phrases(), key=len, reverse=True), sorted(RELATIVE_STATES, key=len, reverse=True),
            sorted(CORRECTION_MARKERS, key=len, reverse=True),
            [p.split() for p in sorted(STAY_PHRASES, key=lambda p: -len(p.split()))])


@lru_cache(maxsize=1)
def lexicon() -> frozenset[str]:
    """Every word a correction is spelled against: the parser's own and common English."""
    words = set(COMMON) | set(FILLERS) | ROTATE_WORDS | NEGATIONS | GOAL_VERBS | GOAL_PREPOSITIONS
    words |= STATE_ERROR_VERBS | REQUEST_WORDS | TOO | CONJUNCTIONS | set(SHORTHANDS.values())
    for group in (DIRECTION_PHRASES.values(), [STAY_PHRASES, CLOSE_WORDS, OPEN_WORDS, ALIGN_PHRASES]):
        for phrases in group:
            for phrase in phrases:
                words.update(phrase.split())
    for key in RELATIVE_STATES:
        words.update(key)
    words |= {"needle", "handle", "ring", "tripod", "peg", "nut", "pod", "holder", "machine", "lid", "can", "bin",
              "rod", "post", "tip", "hole", "coffee", "square", "teeth", "cup", "mug", "block", "box", "wrist"}
    return frozenset(w for w in words if w.isalpha() or "'" in w)


def _distance(a: str, b: str, limit: int) -> int:
    """Damerau-Levenshtein (optimal string alignment) distance, cut at ``limit`` + 1."""
    if abs(len(a) - len(b)) > limit:
        return limit + 1
    prev2: list[int] = []
    prev = list(range(len(b) + 1))
    for i in range(1, len(a) + 1):
        cur = [i] + [0] * len(b)
        for j in range(1, len(b) + 1):
            cost = 0 if a[i - 1] == b[j - 1] else 1
            cur[j] = min(prev[j] + 1, cur[j - 1] + 1, prev[j - 1] + cost)
            if i > 1 and j > 1 and a[i - 1] == b[j - 2] and a[i - 2] == b[j - 1]:
                cur[j] = min(cur[j], prev2[j - 2] + 1)
        if min(cur) > limit:
            return limit + 1
        prev2, prev = prev, cur
    return prev[-1]


@lru_cache(maxsize=1)
def dictionary() -> frozenset[str]:
    """English headwords (GCIDE, from the ``english-words`` package), lower case: never typos."""
    from english_words import get_english_words_set

    return frozenset(get_english_words_set(["gcide"], alpha=True, lower=True))


def is_english(word: str) -> bool:
    """``word`` or its stem is a dictionary word ("letting" -> "let", "slipped" -> "slip")."""
    words = dictionary()
    if word in words:
        return True
    for suffix, repl in (("ing", ""), ("ing", "e"), ("ed", ""), ("ed", "e"), ("es", ""), ("s", ""), ("ly", ""),
                         ("ier", "y"), ("iest", "y"), ("ied", "y"), ("er", ""), ("est", ""), ("n't", "")):
        if word.endswith(suffix) and len(word) > len(suffix) + 2:
            stem = word[: -len(suffix)] + repl
            if stem in words or (len(stem) > 2 and stem[-1] == stem[-2] and stem[:-1] in words):
                return True
    return False


@lru_cache(maxsize=1)
def command_words() -> frozenset[str]:
    """The words that carry a command (directions, turns, gripper verbs, stay): preferred in ties."""
    words: set[str] = set(ROTATE_WORDS)
    for phrases in [*DIRECTION_PHRASES.values(), STAY_PHRASES, CLOSE_WORDS, OPEN_WORDS]:
        for phrase in phrases:
            words.update(phrase.split())
    return frozenset(words - set(COMMON) | {"left", "right", "up", "down", "back", "close", "open", "hold"})


@lru_cache(maxsize=4096)
def correct(word: str, extra: frozenset[str] = frozenset()) -> str:
    """``word`` spelled as the nearest known word (itself if known, or nothing is near enough).

    A typo keeps its first letter (or swaps the first two), so only such candidates count; at equal
    distance a command word wins over a common word, then a word at least as long (typing drops
    letters more often than it adds them), then the alphabet (deterministic)."""
    known = lexicon() | extra
    if word in known or not word.isalpha() or len(word) < 3 or (word not in NOT_WORDS and is_english(word)):
        return word
    limit = 1 if len(word) <= 5 else 2
    commands = command_words() | extra
    best, best_key = word, None
    for candidate in sorted(known):
        if abs(len(candidate) - len(word)) > limit or len(candidate) < 3:
            continue
        if candidate[0] != word[0] and not (candidate[:2] == word[1::-1]):
            continue
        d = _distance(word, candidate, limit)
        swap = sorted(candidate) == sorted(word)
        if d > limit or (len(word) <= 3 and not (swap or len(candidate) > len(word))):
            continue  # three letters: only a swap ("lwo") or a dropped letter ("opn")
        # a dropped letter first ("shft"), then a swap ("lfet"), then a wrong letter, then an extra one
        kind = 0 if len(candidate) > len(word) else 1 if swap else 2 if len(candidate) == len(word) else 3
        key = (d, kind, candidate not in commands)
        if best_key is None or key < best_key:
            best, best_key = candidate, key
    if best_key is not None:
        return best
    for cut in range(2, len(word) - 1):  # "grabit" -> "grab it"
        head, tail = word[:cut], word[cut:]
        if head in known and tail in known and len(head) > 1 and len(tail) > 1:
            return f"{head} {tail}"
    return word


def normalise(text: str, nouns: tuple[str, ...] = ()) -> list[str]:
    """Words and clause marks (``,``) of a correction, spelled and expanded; fillers and repeats out."""
    text = text.lower().replace("\u2019", "'").replace("\u2018", "'").replace("`", "'")
    text = re.sub(r"\bcounter[\s-]+clock\s*wise\b", "counterclockwise", text)
    text = re.sub(r"\banti[\s-]+clock\s*wise\b", "counterclockwise", text)
    text = re.sub(r"\bclock\s+wise\b", "clockwise", text)
    text = re.sub(r"(\d+)\s*(cm|mm|in|inch|inches)\b", r" \2 ", text)
    raw = re.findall(r"[a-z][a-z'/&-]*|[&]|[.,;:!?]+|\.\.\.|—|–", text)
    extra = frozenset(w for noun in nouns for w in noun.split())
    words: list[str] = []
    for token in raw:
        if re.fullmatch(r"[.,;:!?—–]+|\.\.\.", token):
            if words and words[-1] != ",":
                words.append(",")
            continue
        token = token.strip("'-/")
        if not token:
            continue
        if token.endswith("'s") and token[:-2] in extra:
            token = token[:-2]
        token = SHORTHANDS.get(token, token)
        for piece in token.split():
            piece = SHORTHANDS.get(piece, piece)
            fixed = correct(piece, extra) if piece not in SHORTHANDS.values() else piece
            fixed = SHORTHANDS.get(fixed, fixed)
            words.extend(fixed.split())
    words = [("you're" if w == "ur" and i + 1 < len(words) and words[i + 1] in {"too", "a", "way", "so", "still",
                                                                                 "off", "almost", "not", "right",
                                                                                 "close", "at", "on", "in"}
              else "your" if w == "ur" else w) for i, w in enumerate(words)]
    out: list[str] = []
    i = 0
    while i < len(words):
        pair = tuple(words[i:i + 2])
        if pair in TWO_WORD_FILLERS:
            i += 2
            continue
        if words[i] in FILLERS and not (words[i] == "now" and out and out[-1] in {"right"}):
            i += 1
            continue
        out.append(words[i])
        i += 1
    deduped: list[str] = []
    for n in (3, 2, 1):  # "go left go left" -> "go left"; "dont dont" -> "dont"
        deduped = []
        j = 0
        while j < len(out):
            if j >= n and out[j:j + n] == out[j - n:j] and out[j] != ",":
                j += n
                continue
            deduped.append(out[j])
            j += 1
        out = deduped
    return out


@dataclass
class Clause:
    words: list[str]
    overrides: bool = False  # after a self-correction marker
    state: bool = False  # describes the robot (its error)
    purpose: bool = False  # a subordinate clause (so / until / to / because ...)


def clauses(words: list[str]) -> list[Clause]:
    out: list[Clause] = []
    current: list[str] = []
    marker = {"overrides": False, "purpose": False}

    def close() -> None:
        if current:
            out.append(Clause(list(current), overrides=marker["overrides"], purpose=marker["purpose"]))
        current.clear()

    i = 0
    while i < len(words):
        w = words[i]
        hit = next((m for m in _longest_first()[2] if tuple(words[i:i + len(m)]) == m), None)
        if w == ",":
            if current:  # a comma right after a marker ("no, sorry, down") keeps it
                close()
                marker = {"overrides": False, "purpose": False}
            i += 1
            continue
        if hit and not (hit == ("no",) and i + 1 < len(words) and (words[i + 1] in {"more", "need", "longer"}
                                                                  or (words[i + 1] in command_words() and
                                                                      words[i + 1] not in DIRECTION_WORDS))) \
                and not (hit in (("i", "want"), ("i", "need")) and not current and not out):
            close()
            marker = {"overrides": True, "purpose": False}
            if hit in (("other", "way"), ("opposite",)):
                current.extend(hit)  # "the other way" is what it asks for
            i += len(hit)
            continue
        if w in CONJUNCTIONS and not current:  # "so you're too far left": a leading conjunction
            marker["purpose"] = marker["purpose"] or (w in PURPOSE_MARKERS and w not in {"and", "then", "or", "so"}
                                                      and bool(out))
            i += 1
            continue
        if w in CONJUNCTIONS and current:
            close()
            marker = {"overrides": marker["overrides"] if w in {"and", "then"} else False,
                      "purpose": w in PURPOSE_MARKERS and w not in {"and", "then", "or"}
                      # "so you can grab it" is a purpose, "so turn left" a request
                      and not (w == "so" and i + 1 < len(words) and words[i + 1] not in {"that", "you", "it", "we"})}
            if w in {"instead", "rather"}:
                marker["overrides"] = True
            i += 1
            continue
        current.append(w)
        i += 1
    close()
    for clause in out:
        clause.state = _is_state(clause.words)
    return out


def _is_state(words: list[str]) -> bool:
    for opener in STATE_OPENERS:
        n = len(opener)
        if tuple(words[:n]) == opener:
            rest = words[n:]
            present = opener in (("you're",), ("you", "are"), ("you've",), ("you", "were"), ("you", "still"))
            if present and any(r in REQUEST_WORDS for r in rest[:3]) and not any(r in TOO for r in rest[:3]):
                return False  # "you need to go left", "you have to move up"
            return True
    return False


def _negated(words: list[str], i: int, window: int = 3) -> bool:
    before = words[max(0, i - window):i]
    if not before:
        return False
    if "don't" in before or "never" in before or "not" in before or "stop" in before or "quit" in before \
            or "avoid" in before or "without" in before:
        # "don't go left", "not left"; but "not only", and a "not" that belongs to an earlier verb ("don't
        # move ... left") is still a negation of that move
        return True
    return before[-1] == "no"


@dataclass
class Candidate:
    value: str  # a motion, "stay", or "toward:<object>"
    clause: int
    kind: str  # direction / relative / goal / stay / rotate
    overrides: bool
    purpose: bool


def _directions(clause: Clause, index: int, nouns: list[str]) -> list[Candidate]:
    words = clause.words
    out: list[Candidate] = []
    phrases = _phrases()
    ordered, relative_states, _, stays = _longest_first()
    i = 0
    rotate_clause = any(w in ROTATE_WORDS for w in words) or any(
        " ".join(words[j:j + 2]) in ALIGN_PHRASES or " ".join(words[j:j + 3]) in ALIGN_PHRASES
        for j in range(len(words)))

    def add(value: str, kind: str) -> None:
        out.append(Candidate(value, index, kind, clause.overrides, clause.purpose))

    while i < len(words):
        # relative states: "too high", "scraping the table", "stopping short"
        rel = next((k for k in relative_states if tuple(words[i:i + len(k)]) == k), None)
        if rel and not _negated(words, i, 1):
            add(RELATIVE_STATES[rel], "relative")
            i += len(rel)
            continue
        if " ".join(words[i:i + 2]) in ALIGN_PHRASES or " ".join(words[i:i + 3]) in ALIGN_PHRASES:
            i += 2
            continue
        hit = next((p for p in ordered if tuple(words[i:i + len(p)]) == p), None)
        if hit is None:
            i += 1
            continue
        motion, w = phrases[hit], words[i]
        after = words[i + len(hit)] if i + len(hit) < len(words) else ""
        before = words[i - 1] if i > 0 else ""
        skip = False
        if hit == ("right",) and (after in RIGHT_NOT_DIRECTION_AFTER or before in RIGHT_NOT_DIRECTION_BEFORE) \
                and not (before in {"to", "your", "the", "go", "move", "shift", "slide", "more", "bit", "little",
                                    "far", "further", "farther", "over", "come", "bear", "veer", "head", "and"}
                         and after not in {"there", "here", "now", "at", "on", "onto", "above", "over", "where", "next",
                                           "below", "under", "in", "into", "by", "beside", "behind", "spot",
                                           "place", "position", "angle", "way", "time", "one", "thing", "amount",
                                           "height", "track", "moment", "orientation", "distance"}):
            skip = True
        if hit == ("back",) and after in {*DIRECTION_PHRASES["left"], *DIRECTION_PHRASES["right"], "up", "down",
                                          "over", "to", "toward", "into", "onto", "in", "on", "where", "there",
                                          "here", "again", "forward", "higher", "lower"}:
            skip = True  # "come back right", "go back to the can": a verb's particle
        if hit == ("back",) and before in {"put", "bring", "set", "get", "give", "it", "lean"}:
            skip = True
        if hit == ("up",) and (before in NOT_UP_BEFORE or (before == "it" and i > 1 and words[i - 2] in
                                                           NOT_UP_BEFORE | {"keep", "open", "close", "pick"})):
            skip = True  # "open it up", "keep it up", "line up"
        if hit == ("up",) and after == "with" and any(w in {"line", "square", "match", "level"} for w in words):
            skip = True
        if hit == ("ahead",) and before == "go" and after in {"and", ""}:
            skip = True  # "go ahead and grasp it": carry on
        if hit == ("back", "up") and "pick" in words[max(0, i - 4):i]:
            skip = True  # "pick the can back up": take it again
        if hit == ("down",) and before in NOT_DOWN_BEFORE and before not in {"come", "drop"}:
            skip = True
        if w == "lower" and before in {"too", "is", "be", "are", "you're", "a"} and after in {"than", ""}:
            skip = True
        if w in ("higher",) and before in {"too", "is", "are", "you're"} and after in {"than"}:
            skip = True
        if motion in ("left", "right") and rotate_clause and before in {"turn", "rotate", "twist", "spin", "swivel",
                                                                        "it", "wrist", "hand", "gripper"}:
            motion = "rotate_ccw" if motion == "left" else "rotate_cw"
        if not skip:
            negated = _negated(words, i)
            too = _too_before(words, i)
            if clause.state or too or after in {"too"} or \
                    (after == "of" and motion in OPPOSITE and (words[i + len(hit) + 1:i + len(hit) + 2] or [""])[0]
                     not in {"where", "you", "yourself", "your", "here"}):
                # where the robot is, or past where it should be: the way to go is the opposite
                # "you're a bit left of it", "too far to the left", "you went left": go the other way
                motion = OPPOSITE.get(motion, motion)
                add(motion, "relative")
            elif negated:
                out.append(Candidate("not:" + motion, index, "negated", clause.overrides, clause.purpose))
            else:
                add(motion, "direction")
        i += len(hit)
    if not any(c.kind in ("direction", "relative") for c in out) and rotate_clause and not clause.state:
        if not (words and words[0] in {"don't", "not", "never"}):
            add("rotate", "rotate")
    if any(tuple(words[j:j + 2]) == ("other", "way") or words[j] == "opposite" for j in range(len(words))):
        add("other_way", "other")
    # goals: "go to the can", "reach for the needle", "get over the peg"
    if not clause.state:
        target = _goal(words, nouns)
        if target:
            add("toward:" + target, "goal")
    for parts in stays:
        phrase = " ".join(parts)
        for j in range(len(words)):
            if words[j:j + len(parts)] == parts:
                nxt = words[j + len(parts)] if j + len(parts) < len(words) else ""
                if phrase in ("stop", "halt") and nxt not in {"", "there", "here", "right", "now", ","}:
                    continue
                if phrase == "remain" and nxt not in {"", "there", "here", "still", "where"}:
                    continue
                add("stay", "stay")
                break
        else:
            continue
        break
    return out


def _too_before(words: list[str], i: int) -> bool:
    """A "too" (or "overshot", "past") before the direction at ``i`` with only filler between."""
    for j in range(i - 1, max(-1, i - 5), -1):
        if words[j] in TOO:
            return True
        if words[j] not in {"far", "much", "the", "to", "your", "over", "off", "a", "bit", "little", "way", "on",
                            "it", "toward"}:
            return False
    return False


def _goal(words: list[str], nouns: list[str]) -> str | None:
    for j in range(len(words)):
        for noun in nouns:
            parts = noun.split()
            if words[j:j + len(parts)] != parts and words[j:j + len(parts)] != parts[:-1] + [parts[-1] + "s"]:
                continue
            lead = words[max(0, j - 4):j]
            start = max(0, j - 4)
            lead = [x for x in lead if x not in {"the", "a", "that", "this", "your", "its", "it's", "of", "little",
                                                 "bit", "way", "right", "straight", "directly", "other", "second",
                                                 "target", "first", "empty", "correct", "next"}]
            if not lead or "let" in words[start:j]:  # "let go of the can" releases it
                continue
            bare = words[:j] and words[0] in {"to", "toward", "over"} and all(
                x in {"to", "toward", "over", "the", "a", "your"} for x in words[:j])
            if lead[-1] in GOAL_PREPOSITIONS or (lead[-1] in GOAL_VERBS and lead[-1] not in {"over", "back"}):
                if lead[-1] == "at" and not any(x in GOAL_VERBS for x in lead):
                    continue
                if lead[-1] in {"for", "over", "above", "onto", "by", "near", "to"} and not bare and not any(
                        x in GOAL_VERBS or x in {"toward", "closer", "nearer", "get", "reach"} for x in lead):
                    continue
                return noun
    return None


_CLOSE = sorted(CLOSE_WORDS, key=lambda p: -len(p.split()))
_OPEN = sorted(OPEN_WORDS, key=lambda p: -len(p.split()))


# "hold off on closing", "too early to grab": what follows is not to be done yet
DEFERRALS = (("hold", "off"), ("wait", "with"), ("too", "early"), ("too", "soon"), ("no", "need"), ("not", "yet"),
             ("don't", "want"), ("hold", "off", "on"))
# the object was lost: to take it again the gripper must open first
LOST = {"dropped", "drop", "lost", "fell", "slipped", "slip", "fallen", "dropping"}
AGAIN = {"again", "retrieve", "regrasp", "re-grasp"}


def _deferred(words: list[str], i: int) -> bool:
    for j in range(max(0, i - 4), i):
        if any(tuple(words[j:j + len(d)]) == d for d in DEFERRALS):
            return True
    return False


def _lost(parts: list[Clause]) -> bool:
    """The correction reports the object lost ("you dropped it", "the can fell") or asks to take it
    again: the gripper is to open, whatever verb of grasping follows."""
    for clause in parts:
        words = clause.words
        if any(w in LOST for w in words) and (clause.state or any(w in {"it", "the", "you"} for w in words)):
            if not any(w in {"don't", "not", "never"} for w in words):
                return True
        if "let" in words and "go" in words and clause.state:
            return True
        if any(w in AGAIN for w in words) and any(w in {"grab", "get", "pick", "grasp", "retrieve", "take", "back"}
                                                  for w in words):
            return True
        if "pick" in words and "back" in words[words.index("pick"):]:
            return True
    return False


def _gripper(parts: list[Clause], moving: bool = False) -> tuple[str, bool]:
    """The gripper command (open / close / keep) and whether any was found. With ``moving`` (the
    correction asks for a motion), a grasp verb in an infinitive ("move down to grab it") says what
    the motion is for, not what the gripper is to do now."""
    if _lost(parts):
        return "open", True
    found: list[tuple[bool, str]] = []  # (overrides, value)
    for clause in parts:
        words = clause.words
        i = 0
        while i < len(words):
            close = next((p for p in _CLOSE if words[i:i + len(p.split())] == p.split()), None)
            opened = next((p for p in _OPEN if words[i:i + len(p.split())] == p.split()), None)
            phrase = close if close and (not opened or len(close) >= len(opened)) else opened
            if phrase is None:
                i += 1
                continue
            n = len(phrase.split())
            after = words[i + n] if i + n < len(words) else ""
            before = words[i - 1] if i > 0 else ""
            value = "close" if phrase == close else "open"
            skip = False
            if phrase in ("hold", "holding", "hold it") and after in {"still", "there", "position", "your", "that",
                                                                        "steady", "on", "up"} and phrase != "hold on":
                skip = after not in {"on"}
            if phrase == "hold it" and after in {"there", "still", "steady", "right", "up", "higher", "lower"}:
                skip = True
            if phrase == "close" and after in {"to", "enough", "by", "in"}:
                skip = True  # "close to the can": near
            if phrase in ("drop", "drop the") and after in {"down", "lower", "a", "it's", "by", "onto"}:
                skip = phrase == "drop" and after in {"down", "lower", "a", "by"}
            if phrase == "spread" and after not in {"your", "the", "fingers", "them", "out", "open", ""}:
                skip = True
            if phrase in ("let the", "let it"):  # "let the can go", "let it drop"
                rest = words[i + n:i + n + 3]
                skip = not any(r in {"go", "drop", "fall", "slip", "down", "loose", "out"} for r in rest)
                if phrase == "let the" and after not in {"can", "nut", "needle", "pod", "handle", "thing"}:
                    skip = True
            if phrase == "open" and after in {"space", "area", "side", "end"}:
                skip = True
            if phrase == "pick it" and after != "up":
                skip = True
            if clause.state and before in {"you're", "are", "still", "were", "is", "you've", "been", "already",
                                            "keep", "kept"} | {"you"} and phrase not in ("close",):
                skip = True  # "you're still holding it": what it does, not a command
            if clause.state and phrase == "holding":
                skip = True
            if phrase in ("hold", "hold on") and after == "off":
                skip = True  # "hold off on closing" defers, it does not grip
            if moving and (before == "to" or (clause.purpose and before in {"can", "could"})) and value == "close" \
                    and not _deferred(words, i):
                skip = True  # "go down to grab the can": the grasp is the motion's purpose
            if not skip:
                negated = _negated(words, i, 2) or (before in {"yet"} and _negated(words, i - 1, 2)) \
                    or _deferred(words, i)
                if negated and before == "stop" and value == "close":
                    value = "open"  # "stop squeezing"
                elif negated:
                    value = "open" if value == "close" else "close"
                found.append((clause.overrides, value))
            i += n
    if not found:
        return "keep", False
    overriding = [v for o, v in found if o]
    return (overriding or [v for _, v in found])[-1], True


def parse(text: str, scene: Scene) -> tuple[Intent, dict]:
    """The intent of ``text`` in ``scene`` and what the parse found (for the audit and the combiner)."""
    nouns = scene.nouns()
    words = normalise(text, tuple(nouns))
    parts = clauses(words)
    candidates = [c for k, clause in enumerate(parts) for c in _directions(clause, k, nouns)]
    moving = any(c.kind in ("direction", "relative", "goal") for c in candidates)
    gripper, has_gripper = _gripper(parts, moving)
    negated = [c.value[4:] for c in candidates if c.kind == "negated"]
    live = [c for c in candidates if c.kind not in ("negated",)]
    for c in live:
        if c.kind == "other":  # "not clockwise, the other way": the negated direction's opposite
            c.value = OPPOSITE.get(negated[-1], "none") if negated else "none"
            c.kind = "direction" if c.value != "none" else "other"
    live = [c for c in live if c.kind != "other"]
    motion, target, how = "none", None, "nothing"
    if live:
        later = [c for c in live if c.overrides]
        pool = [c for c in live if c.clause == later[-1].clause] if later else live
        main = [c for c in pool if not c.purpose] or pool
        # a direction (named or relative) first, then a turn, a goal, a stay; the first of its kind
        for kinds in (("direction", "relative"), ("rotate",), ("goal",), ("stay",)):
            hits = [c for c in main if c.kind in kinds]
            if hits:
                pick = hits[0]
                how = pick.kind
                if pick.value.startswith("toward:"):
                    motion, target = "toward", scene.landmark(pick.value[len("toward:"):])
                elif pick.value == "stay":
                    motion = "none"
                else:
                    motion = pick.value
                break
    if motion == "rotate":
        target = _rotate_target(words, scene)
    found = how != "nothing" or has_gripper
    detail = {"words": " ".join(words), "how": how, "found": found,
              "clauses": [" ".join(c.words) + (" [overrides]" if c.overrides else "") + (" [state]" if c.state else "")
                          for c in parts]}
    return Intent(gripper=gripper, motion=motion, target=target), detail


def _rotate_target(words: list[str], scene: Scene) -> str | None:
    text = " " + " ".join(words) + " "
    best, where = None, -1
    for noun in scene.nouns():
        at = text.rfind(f" {noun} ")
        if at > where:
            best, where = noun, at
    return scene.landmark(best) if best else None


class RuleReader:
    """The parser alone: a reading for every correction, "none" / "keep" where it finds nothing."""

    name = "rules"
    model_id = "rules-v2"

    def read(self, text: str, scene: Scene) -> tuple[Intent, dict]:
        return parse(text, scene)
