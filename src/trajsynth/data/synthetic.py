"""A seeded, Robobarista-like synthetic dataset (`data=synthetic`, the default data source).

The real dataset (thesis Section 5-1) has 116 objects, 249 segmented parts, 250 manual steps
(point-cloud/language pairs) and 1225 crowd-sourced demonstrations by 71 users. The thesis's
t-SNE of the pair embeddings (Section 5-5-1, Figure 5-16) shows the task families this
generator imitates, each with its own part geometry, instruction wording and gripper pattern
(Table 5-1: holding trajectories never change the gripper, closed ones rarely, open ones
grasp and release):

- ``hold_below``: hold a cup below a nozzle or spout; "hold" throughout, one smooth curve.
- ``press_button``: push or press a button; "close" throughout, approach-press-retreat.
- ``pull_lever``: push / pull down a lever or handle; open-close-open (grasp, move, release).
- ``rotate_knob``: turn a knob (or dial) clockwise or counterclockwise; grasp, rotate about
  the part axis, release.
- ``squeeze_trigger``: squeeze a trigger; grasp, squeeze, release.
- ``pull_door``: pull a door handle; grasp, pull along the door's arc, release or keep holding.

Everything lives in the object-part frame (metres): -z along gravity, the robot in front of
the part approaches it along +y from negative y. "Clockwise" is as the robot sees the part,
looking along +y, which is a positive rotation about +y.

Clean families alone are far too easy (the DME retrieved a good demonstration for 98-100% of
the synthetic test pairs, 65% on the real export), so four knobs make the data as hard as the
real one (``generate_synthetic`` and ``params.yaml`` say what each does): ``family_overlap``
(look-alike parts, push-down levers), ``user_style`` (each user's own persistent habits),
``instruction_ambiguity`` (vague steps that fit several families) and ``part_pose_spread``
(parts turned about the vertical, so they do not all face the robot). Motions are made in the
part's own frame, facing the robot, and turned with the part.

One ``np.random.default_rng(seed)`` drives all of it, so a seed fixes the dataset; a part, a
step and a demonstration each draw from a generator of their own seeded from it, so changing
one knob changes only what that knob controls.
"""

from __future__ import annotations

import operator
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from .records import Demonstration, PartCloud, Pair, RawDataset, gripper_one_hot

FAMILIES = ("hold_below", "press_button", "pull_lever", "rotate_knob", "squeeze_trigger", "pull_door")

# Gripper statuses of a demonstration with repeats collapsed, per family (what tests check).
GRIPPER_PATTERNS = {
    "hold_below": (("hold",),),
    "press_button": (("close",),),
    "pull_lever": (("open", "close", "open"), ("close",)),  # ("close",): a push-down lever (family_overlap)
    "rotate_knob": (("open", "close", "open"),),
    "squeeze_trigger": (("open", "close", "open"),),
    "pull_door": (("open", "close", "open"), ("open", "close")),  # some users never let go
}

# Share of parts per family, chosen so the gripper mix over all demonstrations resembles the
# real one (about 31% of demonstrations hold, 23% start closed, 46% start open).
FAMILY_SHARES = {
    "hold_below": 0.29,
    "press_button": 0.25,
    "pull_lever": 0.16,
    "rotate_knob": 0.12,
    "squeeze_trigger": 0.08,
    "pull_door": 0.10,
}

# Default difficulty (generate_synthetic explains each knob; params.yaml's data.synthetic
# holds the tracked values). Chosen so that the DME's nearest-neighbour retrieval on the
# synthetic test pairs is about as accurate as on the real export.
DIFFICULTY = {
    "family_overlap": 0.4,
    "user_style": 1.0,
    "instruction_ambiguity": 0.3,
    "part_pose_spread": 90.0,
}

SKIPPED_OBJECT_NUMBERS = (28, 36, 41, 100)  # missing in the real dataset too
N_FOLDS = 5
POSITION_LIMIT = 0.48  # metres; real positions lie within about -0.46..0.38

COLOURS = {
    "red": (200, 30, 35),
    "blue": (30, 70, 190),
    "green": (40, 160, 60),
    "white": (235, 235, 230),
    "black": (25, 25, 28),
    "silver": (180, 182, 188),
    "yellow": (230, 200, 40),
    "orange": (240, 130, 30),
    "grey": (120, 120, 125),
    "brown": (110, 70, 40),
    "purple": (120, 50, 150),
    "pink": (230, 120, 170),
}


# ----------------------------------------------------------------------------------------
# Objects and their wording


@dataclass(frozen=True)
class ObjectKind:
    noun: str  # what the instructions call the object
    families: dict  # family -> weight of a part of this object having it
    things: tuple  # what it dispenses or works on (drinks, paper, ...)
    purposes: dict  # family -> purpose phrases ("{thing}" is filled in)


_DRINK_PURPOSES = ("dispense {thing}", "pour {thing}", "fill the cup with {thing}", "get {thing}")

KINDS = (
    ObjectKind(
        "coffee machine",
        {"hold_below": 3, "press_button": 3, "rotate_knob": 1},
        ("coffee", "espresso", "decaf", "cappuccino", "latte", "mocha", "hot water", "milk", "cream"),
        {"press_button": ("brew {thing}", "start brewing", "make a {thing}", "turn on the machine"),
         "rotate_knob": ("choose the strength", "select a bigger cup", "froth the milk")},
    ),
    ObjectKind(
        "espresso maker",
        {"hold_below": 2, "press_button": 2, "pull_lever": 1},
        ("espresso", "coffee", "steamed milk"),
        {"press_button": ("brew {thing}", "start the pump"),
         "pull_lever": ("lock the filter", "release the steam")},
    ),
    ObjectKind(
        "juice dispenser",
        {"hold_below": 3, "pull_lever": 2, "press_button": 1},
        ("orange juice", "apple juice", "white grape juice", "passion orange guava juice",
         "cranberry juice", "pineapple juice", "lemonade", "fruit punch"),
        {"press_button": _DRINK_PURPOSES, "pull_lever": _DRINK_PURPOSES},
    ),
    ObjectKind(
        "soda fountain",
        {"hold_below": 3, "press_button": 2, "pull_lever": 1},
        ("cola", "root beer", "ginger ale", "iced tea", "sparkling water", "diet cola", "orange soda"),
        {"press_button": _DRINK_PURPOSES, "pull_lever": _DRINK_PURPOSES},
    ),
    ObjectKind(
        "water cooler",
        {"pull_lever": 2, "press_button": 1, "hold_below": 2},
        ("cold water", "hot water"),
        {"press_button": _DRINK_PURPOSES, "pull_lever": _DRINK_PURPOSES},
    ),
    ObjectKind(
        "tea urn",
        {"pull_lever": 2, "hold_below": 2, "rotate_knob": 1},
        ("tea", "hot water", "green tea", "chai", "hot chocolate"),
        {"pull_lever": _DRINK_PURPOSES, "rotate_knob": ("open the tap", "set the temperature")},
    ),
    ObjectKind(
        "cereal dispenser",
        {"rotate_knob": 3, "hold_below": 2},
        ("cereal", "granola", "cornflakes", "nuts", "candy"),
        {"rotate_knob": ("dispense {thing}", "fill the bowl with {thing}")},
    ),
    ObjectKind(
        "stapler",
        {"pull_lever": 1},
        ("paper",),
        {"pull_lever": ("staple the paper", "staple the papers together")},
    ),
    ObjectKind(
        "hole punch",
        {"pull_lever": 1},
        ("paper",),
        {"pull_lever": ("punch holes", "punch holes in the paper")},
    ),
    ObjectKind(
        "paper cutter",
        {"pull_lever": 1},
        ("paper",),
        {"pull_lever": ("cut the paper", "trim the sheet")},
    ),
    ObjectKind(
        "toilet",
        {"pull_lever": 2, "press_button": 1},
        ("water",),
        {"pull_lever": ("flush",), "press_button": ("flush", "flush the toilet")},
    ),
    ObjectKind(
        "faucet",
        {"rotate_knob": 2, "pull_lever": 1, "hold_below": 1},
        ("water", "hot water", "cold water"),
        {"rotate_knob": ("start the water", "stop the water", "get hot water", "adjust the temperature"),
         "pull_lever": ("start the water", "get {thing}")},
    ),
    ObjectKind(
        "stove",
        {"rotate_knob": 3, "press_button": 1},
        ("burner", "gas"),
        {"rotate_knob": ("light the burner", "turn off the gas", "lower the heat"),
         "press_button": ("ignite the burner", "start the timer")},
    ),
    ObjectKind(
        "toaster",
        {"pull_lever": 2, "rotate_knob": 1, "press_button": 1},
        ("bread", "toast", "bagel"),
        {"pull_lever": ("toast the bread", "lower the bagel"),
         "rotate_knob": ("set the darkness", "choose the toasting time"),
         "press_button": ("cancel toasting", "pop the toast")},
    ),
    ObjectKind(
        "microwave",
        {"pull_door": 2, "press_button": 2, "rotate_knob": 1},
        ("food", "popcorn"),
        {"pull_door": ("put the food inside", "take out the popcorn"),
         "press_button": ("open the door", "start heating", "heat the {thing}", "stop the timer"),
         "rotate_knob": ("set the timer", "set the power level")},
    ),
    ObjectKind(
        "refrigerator",
        {"pull_door": 3, "hold_below": 1, "press_button": 1},
        ("ice", "cold water", "crushed ice"),
        {"pull_door": ("get the milk", "take out a drink"),
         "press_button": ("get {thing}", "switch the light on")},
    ),
    ObjectKind(
        "cabinet",
        {"pull_door": 3},
        ("dishes",),
        {"pull_door": ("get a plate", "put away the dishes")},
    ),
    ObjectKind(
        "oven",
        {"pull_door": 2, "rotate_knob": 2},
        ("pizza", "food"),
        {"pull_door": ("check the pizza", "take out the food"),
         "rotate_knob": ("set the temperature", "preheat the oven", "turn off the oven")},
    ),
    ObjectKind(
        "dishwasher",
        {"pull_door": 2, "press_button": 1},
        ("dishes",),
        {"pull_door": ("load the dishes",), "press_button": ("start the wash", "start the program")},
    ),
    ObjectKind(
        "spray bottle",
        {"squeeze_trigger": 1},
        ("cleaner", "water", "window cleaner"),
        {"squeeze_trigger": ("spray the {thing}", "spray {thing} onto the paper towel", "mist the plants")},
    ),
    ObjectKind(
        "water gun",
        {"squeeze_trigger": 2, "press_button": 1},
        ("water",),
        {"squeeze_trigger": ("shoot water", "squirt water at the target"),
         "press_button": ("pump the tank",)},
    ),
    ObjectKind(
        "glue gun",
        {"squeeze_trigger": 1},
        ("glue",),
        {"squeeze_trigger": ("apply glue", "push out the glue stick")},
    ),
    ObjectKind(
        "drill",
        {"squeeze_trigger": 2, "press_button": 1},
        ("screw",),
        {"squeeze_trigger": ("start the drill", "drive the screw"),
         "press_button": ("reverse the direction", "release the battery")},
    ),
    ObjectKind(
        "remote control",
        {"squeeze_trigger": 2, "press_button": 2},
        ("toy car",),
        {"squeeze_trigger": ("make the car go forward", "drive the toy car"),
         "press_button": ("turn on the toy car", "honk the horn")},
    ),
    ObjectKind(
        "lamp",
        {"rotate_knob": 1, "press_button": 2},
        ("light",),
        {"rotate_knob": ("dim the light", "turn on the light"),
         "press_button": ("turn on the light", "switch off the lamp")},
    ),
    ObjectKind(
        "radio",
        {"rotate_knob": 2, "press_button": 1},
        ("music", "station"),
        {"rotate_knob": ("turn up the volume", "find a station", "change the channel"),
         "press_button": ("turn on the power", "play the music")},
    ),
    ObjectKind(
        "fan",
        {"rotate_knob": 1, "press_button": 2},
        ("air",),
        {"rotate_knob": ("change the speed",), "press_button": ("start the fan", "make it oscillate")},
    ),
    ObjectKind(
        "washing machine",
        {"rotate_knob": 2, "press_button": 1, "pull_door": 1},
        ("laundry", "clothes"),
        {"rotate_knob": ("select the program", "the desired setting"),
         "press_button": ("start the wash", "pause the machine"),
         "pull_door": ("take out the laundry", "load the clothes")},
    ),
    ObjectKind(
        "elevator panel",
        {"press_button": 1},
        ("floor",),
        {"press_button": ("call the elevator", "go to the lobby", "open the door", "close the door")},
    ),
    ObjectKind(
        "vending machine",
        {"press_button": 2, "pull_door": 1},
        ("snack", "chips", "soda"),
        {"press_button": ("buy a {thing}", "get your change"), "pull_door": ("take out the {thing}",)},
    ),
    ObjectKind(
        "blender",
        {"press_button": 2, "rotate_knob": 1},
        ("smoothie", "ice"),
        {"press_button": ("blend the {thing}", "crush the ice", "pulse"),
         "rotate_knob": ("increase the speed", "set the speed")},
    ),
    ObjectKind(
        "safe",
        {"rotate_knob": 2, "pull_door": 1},
        ("lock",),
        {"rotate_knob": ("unlock the safe", "enter the combination"), "pull_door": ("open the safe",)},
    ),
    ObjectKind(
        "beer tap",
        {"pull_lever": 2, "hold_below": 2},
        ("beer", "lager", "ale", "cider"),
        {"pull_lever": ("pour the {thing}", "pour a pint of {thing}")},
    ),
    ObjectKind(
        "kettle",
        {"press_button": 1, "pull_lever": 1},
        ("water",),
        {"press_button": ("boil the {thing}", "open the lid"), "pull_lever": ("switch the kettle on",)},
    ),
    ObjectKind(
        "soap dispenser",
        {"press_button": 2, "hold_below": 1},
        ("soap", "lotion", "sanitizer"),
        {"press_button": ("get some {thing}", "pump out the {thing}")},
    ),
    ObjectKind(
        "gumball machine",
        {"rotate_knob": 2, "pull_door": 1},
        ("gumball", "candy"),
        {"rotate_knob": ("get a {thing}", "release a {thing}"), "pull_door": ("take the {thing}",)},
    ),
    ObjectKind(
        "thermostat",
        {"rotate_knob": 2, "press_button": 1},
        ("heating",),
        {"rotate_knob": ("raise the temperature", "make the room warmer", "make the room cooler"),
         "press_button": ("switch the heating off", "hold the setting")},
    ),
    ObjectKind(
        "shower",
        {"rotate_knob": 2, "pull_lever": 1},
        ("water",),
        {"rotate_knob": ("start the shower", "make the water warmer"), "pull_lever": ("switch to the showerhead",)},
    ),
    ObjectKind(
        "printer",
        {"press_button": 2, "pull_door": 1},
        ("document", "copy"),
        {"press_button": ("print the {thing}", "make a copy", "cancel the job"),
         "pull_door": ("refill the paper tray", "clear the paper jam")},
    ),
    ObjectKind(
        "car",
        {"pull_door": 2, "press_button": 1},
        ("trunk",),
        {"pull_door": ("get in the car", "open the trunk"), "press_button": ("unlock the car", "sound the alarm")},
    ),
    ObjectKind(
        "machine",  # emergency stop on an industrial machine
        {"press_button": 1},
        ("conveyor",),
        {"press_button": ("stop the machine", "stop the conveyor", "reset the machine")},
    ),
)

_HOLD_TEMPLATES = (
    "Hold the cup below the nozzle.",
    "Hold the cup below the {thing} nozzle.",
    "Hold the cup below the {position} nozzle.",
    "Hold the cup below the spout.",
    "Hold the cup below the {position} spout.",
    "Hold the {vessel} below the {thing} spout.",
    "Hold the {vessel} under the {outlet} to get {thing}.",
    "Hold the {vessel} under the {position} {outlet} of the {object}.",
    "Hold a {vessel} below the {outlet} to fill it with {thing}.",
    "Position the {vessel} beneath the {outlet} and wait for the {thing}.",
)
_BUTTON_TEMPLATES = (
    "Push the {colour} button.",
    "Push the {thing} button.",
    "Press the button to {purpose}.",
    "Press the {position} button to {purpose}.",
    "Push the {colour} button to {purpose}.",
    "Hit the button on the {object} to {purpose}.",
    "In an emergency, hit the push-button in the back.",
    "Gently press the {position} button on the {object}.",
    "Firmly push the button to {purpose}.",
)
_LEVER_TEMPLATES = (
    "Pull down the {position} lever to {purpose}.",
    "Push down on the {position} lever to {purpose}.",
    "Push down the lever to {purpose}.",
    "Press down on the handle to {purpose}.",
    "Press down on the {object}'s handle.",
    "Pull down the handle towards you to {purpose}.",
    "Pull the {colour} lever down to {purpose}.",
    "Pull the lever all the way down to {purpose}.",
)
_KNOB_TEMPLATES = (
    "Rotate the knob {direction} to {purpose}.",
    "Turn the {colour} knob {direction} to {purpose}.",
    "Rotate the {position} knob {direction}.",
    "Turn the dial {direction} to {purpose}.",
    "Rotate the handle {direction} to {purpose}.",
    "Twist the knob {direction} until it stops.",
    "Grasp the knob and turn it {direction} to {purpose}.",
)
_TRIGGER_TEMPLATES = (
    "Squeeze the trigger to {purpose}.",
    "Squeeze the {colour} trigger of the {object}.",
    "Pull the trigger to {purpose}.",
    "Squeeze the trigger {count} to {purpose}.",
    "Grab the {object} and squeeze the trigger.",
    "Hold the {object} firmly and squeeze the trigger to {purpose}.",
)
_DOOR_TEMPLATES = (
    "Pull the door handle to open the {object}.",
    "Pull the handle to open the {object} door.",
    "Grab the {position} handle and pull the door open to {purpose}.",
    "Open the {object} door by pulling the handle.",
    "Pull open the door of the {object} to {purpose}.",
    "Turn the handle counterclockwise and pull to open the {object} door.",
    "Swing the {object} door open using the handle.",
)
_SECOND_STEP_TEMPLATES = {  # a part's second manual step, after the first one
    "hold_below": ("Keep the cup below the nozzle until it is full.",),
    "press_button": ("Press the button again to stop.", "Push the {colour} button once more to {purpose}."),
    "pull_lever": ("Push down the lever again to {purpose}.",),
    "rotate_knob": ("Rotate the knob {direction} to turn it off.", "Turn the knob {direction} back."),
    "squeeze_trigger": ("Squeeze the trigger again to {purpose}.",),
    "pull_door": ("Pull the handle again to open the door wider.",),
}
TEMPLATES = {
    "hold_below": _HOLD_TEMPLATES,
    "press_button": _BUTTON_TEMPLATES,
    "pull_lever": _LEVER_TEMPLATES,
    "rotate_knob": _KNOB_TEMPLATES,
    "squeeze_trigger": _TRIGGER_TEMPLATES,
    "pull_door": _DOOR_TEMPLATES,
}
_GENERIC_PURPOSES = {
    "hold_below": ("fill it", "get {thing}"),
    "press_button": ("turn it on", "start it"),
    "pull_lever": ("dispense",),
    "rotate_knob": ("the desired setting", "turn on the power"),
    "squeeze_trigger": ("spray",),
    "pull_door": ("look inside",),
}
_VESSELS = ("cup", "mug", "glass", "bowl", "pitcher", "bottle", "thermos", "carafe")
_OUTLETS = ("nozzle", "spout", "tap", "spigot")
_COUNTS = ("twice", "three times", "once")
_POSITIONS_BY_COUNT = {
    2: (("left", "right"), ("top", "bottom"), ("upper", "lower")),
    3: (("left", "center", "right"), ("top", "middle", "bottom")),
}
_ORDINALS = ("first", "second", "third", "fourth", "fifth", "sixth", "seventh", "eighth")

# Vague manual steps (``instruction_ambiguity``): wording that fits several families, as real
# manuals and crowd workers often write ("Use the handle to get water" may mean a lever, a
# knob or a door). Only the object noun, the purpose and a shared part word remain as hints.
_VAGUE_TEMPLATES = (
    "Use the {object} to {purpose}.",
    "Operate the {object} to {purpose}.",
    "Use the {part_word} to {purpose}.",
    "Use the {position} {part_word} on the {object}.",
    "Work the {part_word} of the {object}.",
    "Operate the {colour} {part_word}.",
    "Activate the {object}.",
    "Get {thing} from the {object}.",
    "Move the {part_word} to {purpose}.",
)
_PART_WORDS = ("handle", "control", "switch", "part")

# Look-alike part geometry (``family_overlap``): a part of the key family may be shaped like one
# of the value family (a lever that is a pull bar, a door handle that is a lever, a knob flat as
# a big button, a button tall as a knob, a trigger that is a short lever), so the point-cloud
# alone no longer tells the motion.
LOOKALIKE = {
    "pull_lever": "pull_door",
    "pull_door": "pull_lever",
    "rotate_knob": "press_button",
    "press_button": "rotate_knob",
    "squeeze_trigger": "pull_lever",
}


# ----------------------------------------------------------------------------------------
# Geometry: points on simple surfaces, in the part's frame (metres)


def _on_axis(axis: int, along: np.ndarray, u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """(n, 3) points with ``along`` on ``axis`` and u, v on the other two axes in order."""
    out = np.empty((along.shape[0], 3))
    others = [a for a in range(3) if a != axis]
    out[:, axis], out[:, others[0]], out[:, others[1]] = along, u, v
    return out


def _frustum(rng, n, r_start, r_end, length, axis, centre):
    """Side of a cone frustum (a cylinder when the radii agree) along ``axis``."""
    s = rng.uniform(0.0, 1.0, n)
    radius = r_start + (r_end - r_start) * s
    angle = rng.uniform(0.0, 2 * np.pi, n)
    pts = _on_axis(axis, (s - 0.5) * length, radius * np.cos(angle), radius * np.sin(angle))
    return pts + centre


def _disc(rng, n, radius, axis, centre, inner=0.0):
    r = np.sqrt(rng.uniform(inner**2, radius**2, n))
    angle = rng.uniform(0.0, 2 * np.pi, n)
    return _on_axis(axis, np.zeros(n), r * np.cos(angle), r * np.sin(angle)) + centre


def _rectangle(rng, n, size_u, size_v, axis, centre):
    u = rng.uniform(-size_u / 2, size_u / 2, n)
    v = rng.uniform(-size_v / 2, size_v / 2, n)
    return _on_axis(axis, np.zeros(n), u, v) + centre


def _box(rng, n, size, centre):
    """Surface of an axis-aligned box, faces chosen by area."""
    size = np.asarray(size, float)
    areas = np.array([size[1] * size[2], size[0] * size[2], size[0] * size[1]])
    face_axis = rng.choice(3, size=n, p=areas / areas.sum())
    pts = rng.uniform(-0.5, 0.5, (n, 3)) * size
    side = rng.choice([-0.5, 0.5], size=n)
    pts[np.arange(n), face_axis] = side * size[face_axis]
    return pts + centre


def _split(rng, n, weights):
    """How many of ``n`` points each primitive gets, proportional to ``weights``."""
    w = np.asarray(weights, float)
    return rng.multinomial(n, w / w.sum())


def _nozzle(rng, n):
    """Downward cone frustum under a horizontal plate (the dispenser's underside)."""
    h, r_tip, r_top = rng.uniform(0.03, 0.06), rng.uniform(0.004, 0.009), rng.uniform(0.011, 0.018)
    plate = rng.uniform([0.06, 0.05], [0.10, 0.08])
    k = _split(rng, n, [0.55, 0.45])
    pts = np.concatenate([
        _frustum(rng, k[0], r_tip, r_top, h, 2, [0.0, 0.0, h / 2]),
        _rectangle(rng, k[1], plate[0], plate[1], 2, [0.0, 0.01, h]),
    ])
    return pts, {"target": np.zeros(3)}


def _button(rng, n):
    """A flat disc facing the robot (-y) with a thin rim, set in a small square panel."""
    r, depth = rng.uniform(0.006, 0.018), rng.uniform(0.003, 0.006)
    panel = rng.uniform(0.045, 0.07)
    k = _split(rng, n, [0.45, 0.15, 0.40])
    # The panel around the button, not behind it: draw plenty, keep those outside the rim.
    panel_pts = _rectangle(rng, 4 * k[2] + 8, panel, panel, 1, np.zeros(3))
    panel_pts = panel_pts[np.hypot(panel_pts[:, 0], panel_pts[:, 2]) > 1.1 * r][: k[2]]
    pts = np.concatenate([
        _disc(rng, k[0] + k[2] - len(panel_pts), r, 1, [0.0, -depth, 0.0]),
        _frustum(rng, k[1], r, r, depth, 1, [0.0, -depth / 2, 0.0]),
        panel_pts,
    ])
    return pts, {"target": np.array([0.0, -depth, 0.0])}


def _lever(rng, n):
    """A long bar sticking out towards the robot (-y) from a pivot hub, tilted up a little."""
    length, thick = rng.uniform(0.08, 0.14), rng.uniform(0.012, 0.022)
    tilt = np.deg2rad(rng.uniform(0.0, 15.0))
    k = _split(rng, n, [0.75, 0.25])
    bar = _box(rng, k[0], [thick, length, thick], [0.0, -length / 2, 0.0])
    c, s = np.cos(tilt), np.sin(tilt)
    bar = bar @ np.array([[1, 0, 0], [0, c, -s], [0, s, c]])  # tip (y < 0) goes up by the tilt
    hub = _frustum(rng, k[1], 0.016, 0.016, 0.04, 0, [0.0, 0.0, 0.0])
    grip = np.array([0.0, -(length - 0.015) * c, (length - 0.015) * s])
    return np.concatenate([bar, hub]), {"target": grip, "pivot": np.zeros(3)}


def _knob(rng, n):
    """A short cylinder along y facing the robot, with a grip ridge across its front face."""
    r, depth = rng.uniform(0.015, 0.03), rng.uniform(0.018, 0.035)
    k = _split(rng, n, [0.45, 0.30, 0.25])
    ridge = [2 * r * 0.9, 0.012, 0.008] if rng.random() < 0.5 else [0.008, 0.012, 2 * r * 0.9]
    pts = np.concatenate([
        _frustum(rng, k[0], r, r, depth, 1, [0.0, -depth / 2, 0.0]),
        _disc(rng, k[1], r, 1, [0.0, -depth, 0.0]),
        _box(rng, k[2], ridge, [0.0, -depth - 0.006, 0.0]),
    ])
    return pts, {"target": np.array([0.0, -depth, 0.0])}


def _trigger(rng, n):
    """A small plate curved in the y-z plane (concave to the robot) under the sprayer head."""
    h, width, bow = rng.uniform(0.03, 0.05), rng.uniform(0.015, 0.025), rng.uniform(0.008, 0.015)
    k = _split(rng, n, [0.6, 0.4])
    z = rng.uniform(-h / 2, h / 2, k[0])
    plate = np.stack([rng.uniform(-width / 2, width / 2, k[0]), -bow * (2 * z / h) ** 2, z], axis=1)
    head = _box(rng, k[1], [0.03, 0.06, 0.03], [0.0, 0.025, h / 2 + 0.02])
    return np.concatenate([plate, head]), {"target": np.zeros(3)}


def _door_handle(rng, n):
    """A horizontal bar along x on two standoffs in front of a door panel (y = 0)."""
    length, radius, gap = rng.uniform(0.10, 0.18), rng.uniform(0.007, 0.012), rng.uniform(0.03, 0.05)
    panel = rng.uniform([0.22, 0.18], [0.32, 0.28])
    k = _split(rng, n, [0.45, 0.45, 0.10])
    foot = np.where(rng.random(k[2]) < 0.5, -0.4, 0.4) * length
    standoffs = _frustum(rng, k[2], 0.006, 0.006, gap, 1, [0.0, -gap / 2, 0.0])
    standoffs[:, 0] += foot
    pts = np.concatenate([
        _rectangle(rng, k[0], panel[0], panel[1], 1, [0.0, 0.0, 0.0]),
        _frustum(rng, k[1], radius, radius, length, 0, [0.0, -gap, 0.0]),
        standoffs,
    ])
    hinge_side = rng.choice([-1.0, 1.0])  # the door swings about a vertical edge of the panel
    hinge = np.array([hinge_side * panel[0] / 2, 0.0, 0.0])
    return pts, {"target": np.array([0.0, -gap, 0.0]), "hinge": hinge}


_GEOMETRY = {
    "hold_below": _nozzle,
    "press_button": _button,
    "pull_lever": _lever,
    "rotate_knob": _knob,
    "squeeze_trigger": _trigger,
    "pull_door": _door_handle,
}


def _missing_anchors(rng, anchors: dict) -> dict:
    """Anchors a look-alike shape lacks for its family's motion: a lever's pivot behind the
    grip, a door's hinge to one side of it."""
    target = anchors["target"]
    out = dict(anchors)
    out.setdefault("pivot", target + np.array([0.0, 0.07, 0.0]))
    side = 1.0 if rng.random() < 0.5 else -1.0
    out.setdefault("hinge", target + np.array([side * rng.uniform(0.10, 0.15), 0.03, 0.0]))
    return out


def make_part_cloud(rng: np.random.Generator, family: str, n_points: int, colour: str, shape: str | None = None):
    """(n_points, 6) x, y, z, r, g, b of one part, centred on its mean, and its anchors.

    Anchors (same frame, after centring) are the points trajectories aim at: ``target``
    always, ``pivot`` for levers and ``hinge`` for doors. Kinect-like noise: 1.5 mm jitter and
    a few stray points. ``shape`` (a family) draws the geometry of another family, a
    look-alike part, with the anchors ``family``'s motion needs.
    """
    xyz, anchors = _GEOMETRY[shape or family](rng, n_points)
    anchors = _missing_anchors(rng, anchors)
    xyz = xyz + rng.normal(0.0, 0.0015, xyz.shape)
    n_stray = int(0.03 * n_points)
    if n_stray:
        stray = rng.choice(n_points, n_stray, replace=False)
        xyz[stray] += rng.uniform(-0.02, 0.02, (n_stray, 3))
    centre = xyz.mean(axis=0)
    xyz -= centre
    anchors = {name: p - centre for name, p in anchors.items()}
    rgb = np.clip(np.array(COLOURS[colour]) + rng.normal(0.0, 12.0, (n_points, 3)), 0, 255).round()
    return np.concatenate([xyz, rgb], axis=1), anchors


# ----------------------------------------------------------------------------------------
# Simulated users


@dataclass
class _UserStyle:
    offset: np.ndarray  # (3,) where this user thinks the part is, relative to where it is
    scale: float  # how large this user's motions are (approach distance, press depth, angles)
    start: np.ndarray  # (3,) preferred start: x, distance in front (-y), z
    base_rotation: Rotation  # preferred gripper orientation
    mean_waypoints: float  # how many waypoints this user clicks ("speed")
    noise_pos: float  # metres
    noise_rot: float  # radians
    lets_go: bool  # releases a door handle at the end
    approach_height: float = 0.0  # metres: comes in this much above (+) or below the part's level
    close_lead: float = 0.0  # share of the last approach still to go when the gripper closes
    retreat: float = 1.0  # how far this user backs off at the end (a multiple of the usual)


# The crowd's typical user, whom ``user_style = 0`` makes everyone: start 8 cm in front,
# gripper yawed 55 degrees, about 7 clicks per demonstration.
_TYPICAL_YAW_DEG = 55.0
_TYPICAL_WAYPOINT_SHARE = 1.3 / 3.3  # the mean of the Beta(1.3, 2.0) draw below


def _make_user(rng: np.random.Generator, spread: float = 1.0) -> _UserStyle:
    """One simulated user's habits, kept across all their demonstrations.

    ``spread`` (``user_style``) scales how far each habit strays from the typical user's: 0
    makes every user the same, 1 is a crowd like the real one's. The draws do not depend on
    ``spread``, so one seed gives the same users, more or less alike.
    """
    yaw, pitch, roll = rng.uniform(-1.0, 1.0), rng.normal(0.0, 1.0), rng.normal(0.0, 1.0)
    offset, start = rng.normal(0.0, 1.0, 3), rng.normal(0.0, 1.0, 3)
    scale, share = rng.uniform(-1.0, 1.0), rng.beta(1.3, 2.0)
    noise_pos, noise_rot, lets_go = rng.uniform(0.0015, 0.004), rng.uniform(0.3, 1.5), rng.random() < 0.5
    height, lead, retreat = rng.normal(0.0, 1.0), rng.random(), rng.uniform(-1.0, 1.0)
    s = float(spread)
    return _UserStyle(
        offset=s * 0.012 * offset,
        scale=float(max(0.3, 1.0 + s * 0.25 * scale)),
        start=np.array([s * 0.05 * start[0], max(0.02, 0.08 + s * 0.025 * start[1]), s * 0.05 * start[2]]),
        base_rotation=Rotation.from_euler(
            "ZYX", [_TYPICAL_YAW_DEG + s * 20.0 * yaw, s * 12.0 * pitch, s * 12.0 * roll], degrees=True),
        mean_waypoints=float(3 + 11 * np.clip(_TYPICAL_WAYPOINT_SHARE + s * (share - _TYPICAL_WAYPOINT_SHARE), 0, 1)),
        noise_pos=float(noise_pos),
        noise_rot=float(np.deg2rad(noise_rot)),
        lets_go=bool(lets_go),
        approach_height=float(s * 0.015 * height),
        close_lead=float(min(0.9, s * 0.35 * lead)),
        retreat=float(max(0.2, 1.0 + s * 0.5 * retreat)),
    )


# ----------------------------------------------------------------------------------------
# Trajectories: keyframes per family, densified, then sampled like a user clicking waypoints


@dataclass
class _Key:
    pos: np.ndarray  # (3,)
    rot: Rotation
    status: str  # gripper status from this keyframe on
    retreat: bool = False  # part of the final move away (dropped by sloppy "no retreat" demos)


def _small_rotation(rng, max_angle: float) -> Rotation:
    axis = rng.normal(size=3)
    return Rotation.from_rotvec(axis / np.linalg.norm(axis) * rng.uniform(0.0, max_angle))


def _start_keys(rng, style, near: np.ndarray, rot: Rotation, status: str) -> list:
    """The approach from the user's start, some 10-25 cm in front, to ``near``: a gentle curve."""
    start = near + np.array([style.start[0], -style.start[1] * style.scale, style.start[2]])
    start = start + rng.normal(0.0, 0.02, 3)
    start_rot = _small_rotation(rng, 0.4) * rot
    bend = np.array([0.0, 0.0, rng.normal(0.0, 0.02)]) + rng.normal(0.0, 0.01, 3)
    mid = 0.5 * (start + near) + 0.3 * bend
    return [_Key(start, start_rot, status), _Key(mid, Rotation.concatenate([start_rot, rot]).mean(), status)]


def _hold_below_keys(rng, style, anchors, task):
    tip = anchors["target"] + style.offset
    # How far below the nozzle is this user's habit (approach_height), but always below it.
    depth = np.clip(rng.uniform(0.05, 0.09) - style.approach_height, 0.035, 0.15)
    end = tip + np.array([rng.normal(0, 0.005), -rng.uniform(0.02, 0.04), -depth])
    start = end + np.array([style.start[0] + rng.normal(0, 0.03),
                            -(style.start[1] * style.scale + rng.uniform(0.0, 0.06)),
                            style.start[2] - rng.uniform(0.0, 0.04)])
    # One smooth quadratic Bezier: forward first, rising under the nozzle at the end.
    ctrl = np.array([end[0] + rng.normal(0, 0.02), start[1] + 0.7 * (end[1] - start[1]), start[2]])
    end_rot = style.base_rotation * _small_rotation(rng, 0.08)
    start_rot = _small_rotation(rng, 0.15) * end_rot
    t = np.linspace(0.0, 1.0, 6)
    points = (1 - t[:, None]) ** 2 * start + 2 * ((1 - t) * t)[:, None] * ctrl + t[:, None] ** 2 * end
    rots = Slerp([0, 1], Rotation.concatenate([start_rot, end_rot]))(t)
    return [_Key(p, r, "hold") for p, r in zip(points, rots)]


def _press_button_keys(rng, style, anchors, task):
    face = anchors["target"] + style.offset
    rot = style.base_rotation * _small_rotation(rng, 0.1)
    before = face + np.array([0.0, -rng.uniform(0.02, 0.05), style.approach_height])
    pressed = face + np.array([0.0, rng.uniform(0.005, 0.015) * style.scale, 0.0])
    back = before + rng.normal(0.0, 0.005, 3)
    away = back + np.array([rng.normal(0, 0.01), -rng.uniform(0.04, 0.1) * style.retreat, rng.normal(0, 0.02)])
    return _start_keys(rng, style, before, rot, "close") + [
        _Key(before, rot, "close"),
        _Key(pressed, rot, "close"),
        _Key(back, rot, "close", retreat=True),
        _Key(away, _small_rotation(rng, 0.2) * rot, "close", retreat=True),
    ]


def _arc_keys(rng, centre, axis, grip, rot, angle, n_steps, status, wobble=0.0):
    """Keyframes of the grip point and gripper turning by ``angle`` about ``axis`` through ``centre``."""
    keys = []
    for s in np.linspace(0.0, 1.0, n_steps + 1)[1:]:
        turn = Rotation.from_rotvec(np.asarray(axis, float) * angle * s)
        keys.append(_Key(centre + turn.apply(grip - centre) + rng.normal(0.0, wobble, 3), turn * rot, status))
    return keys


def _grasp_keys(rng, style, grip, rot):
    """Open approach to just in front of ``grip`` (at the user's height), then close on it; a
    user with a ``close_lead`` closes the gripper before reaching it."""
    before = grip + np.array([0.0, -rng.uniform(0.03, 0.06), rng.uniform(0.0, 0.02) + style.approach_height])
    lead = min(0.9, style.close_lead * rng.uniform(0.5, 1.5))
    keys = _start_keys(rng, style, before, rot, "open") + [_Key(before, rot, "open")]
    if lead > 0.05:
        keys.append(_Key(grip + lead * (before - grip), rot, "close"))
    return keys + [_Key(grip, rot, "close")]


def _release_keys(rng, style, last: _Key, up: float = 0.03):
    """Open at the last pose, then move back towards the robot (and a little up)."""
    away = last.pos + np.array([rng.normal(0, 0.01), -rng.uniform(0.05, 0.1) * style.retreat, rng.uniform(0.0, up)])
    return [_Key(last.pos, last.rot, "open"), _Key(away, last.rot, "open", retreat=True)]


def _pull_lever_keys(rng, style, anchors, task):
    grip = anchors["target"] + style.offset
    rot = style.base_rotation * _small_rotation(rng, 0.1)
    angle = np.deg2rad(rng.uniform(20, 40)) * style.scale
    pivot = anchors["pivot"] + style.offset
    if task.get("push"):
        # A push-down lever (stapler, pump): pressed from above with the gripper closed, no
        # grasp, like a button (``family_overlap``).
        top = grip + np.array([0.0, 0.0, 0.012])
        above = top + np.array([0.0, -rng.uniform(0.0, 0.02), rng.uniform(0.03, 0.06) + abs(style.approach_height)])
        # The tip (y < pivot) goes down: a positive rotation about +x.
        arc = _arc_keys(rng, pivot, [1.0, 0.0, 0.0], top, rot, angle, 3, "close")
        away = arc[-1].pos + np.array([rng.normal(0, 0.01), -rng.uniform(0.04, 0.08) * style.retreat,
                                       rng.uniform(0.02, 0.05)])
        return (_start_keys(rng, style, above, rot, "close") + [_Key(above, rot, "close"), _Key(top, rot, "close")]
                + arc + [_Key(away, arc[-1].rot, "close", retreat=True)])
    # The tip (y < pivot) goes down: a positive rotation about +x.
    arc = _arc_keys(rng, pivot, [1.0, 0.0, 0.0], grip, rot, angle, 3, "close")
    return _grasp_keys(rng, style, grip, rot) + arc[:-1] + _release_keys(rng, style, arc[-1])


def _rotate_knob_keys(rng, style, anchors, task):
    grip = anchors["target"] + style.offset + np.array([0.0, 0.005, 0.0])
    rot = style.base_rotation * _small_rotation(rng, 0.1)
    # At most 170 degrees: a half turn would make the direction ambiguous.
    angle = task["direction"] * np.deg2rad(min(170.0, rng.uniform(90, 160) * style.scale))
    steps = int(np.ceil(abs(angle) / np.deg2rad(30)))  # short steps so slerp turns the right way
    arc = _arc_keys(rng, grip, [0.0, 1.0, 0.0], grip, rot, angle, steps, "close", wobble=0.002)
    return _grasp_keys(rng, style, grip, rot) + arc[:-1] + _release_keys(rng, style, arc[-1])


def _squeeze_trigger_keys(rng, style, anchors, task):
    grip = anchors["target"] + style.offset
    rot = style.base_rotation * _small_rotation(rng, 0.1)
    keys = _grasp_keys(rng, style, grip, rot)
    for _ in range(task["squeezes"]):
        depth = rng.uniform(0.01, 0.02) * style.scale
        squeeze = Rotation.from_rotvec([rng.uniform(0.05, 0.15), 0.0, 0.0]) * rot
        keys += [_Key(grip + [0.0, depth, -0.003], squeeze, "close"),
                 _Key(grip + rng.normal(0, 0.002, 3), rot, "close")]
    return keys[:-1] + _release_keys(rng, style, keys[-1])


def _pull_door_keys(rng, style, anchors, task):
    grip = anchors["target"] + style.offset
    rot = style.base_rotation * _small_rotation(rng, 0.1)
    hinge = anchors["hinge"] + style.offset
    # Pull the handle towards the robot (-y): about +z when the hinge is at +x, else -z.
    sign = 1.0 if hinge[0] > grip[0] else -1.0
    angle = np.deg2rad(rng.uniform(30, 70)) * style.scale
    arc = _arc_keys(rng, hinge, [0.0, 0.0, sign], grip, rot, angle, 3, "close", wobble=0.003)
    keys = _grasp_keys(rng, style, grip, rot) + arc
    return keys[:-1] + _release_keys(rng, style, keys[-1]) if style.lets_go else keys


_KEYFRAMES = {
    "hold_below": _hold_below_keys,
    "press_button": _press_button_keys,
    "pull_lever": _pull_lever_keys,
    "rotate_knob": _rotate_knob_keys,
    "squeeze_trigger": _squeeze_trigger_keys,
    "pull_door": _pull_door_keys,
}


def _densify(keys: list, n_target: int):
    """Dense path through the keyframes: positions linear, orientations slerped.

    Returns positions (M, 3), quaternions (M, 4), statuses (M,) and which samples are
    keyframes (M,). A sample between keyframes i and i+1 has keyframe i's status; a keyframe
    has its own, so a gripper change sits exactly on a keyframe (its own waypoint).
    """
    pos = np.array([k.pos for k in keys])  # (K, 3)
    rots = Rotation.concatenate([k.rot for k in keys])
    lengths = np.linalg.norm(np.diff(pos, axis=0), axis=1)
    angles = (rots[1:] * rots[:-1].inv()).magnitude()
    weight = lengths / 0.01 + angles / np.deg2rad(5) + 0.5  # the 1 cm / 5 degree steps of the loader
    per_segment = np.maximum(1, np.ceil(weight / weight.sum() * n_target)).astype(int)
    params = np.concatenate([i + np.arange(m) / m for i, m in enumerate(per_segment)] + [[len(keys) - 1.0]])
    key_index = np.floor(params).astype(int)
    frac = (params - key_index)[:, None]
    nxt = np.minimum(key_index + 1, len(keys) - 1)
    dense_pos = pos[key_index] * (1 - frac) + pos[nxt] * frac
    dense_quat = Slerp(np.arange(len(keys)), rots)(params).as_quat()
    status = np.array([keys[i].status for i in key_index])
    return dense_pos, dense_quat, status, frac[:, 0] == 0.0


def _pick_waypoints(rng, status: np.ndarray, is_key: np.ndarray, n: int) -> np.ndarray:
    """Indices of ``n`` raw waypoints: the start, every gripper change, the end, then clicks.

    A user clicks corners (keyframes) more often than points along a straight move.
    """
    changes = [0] + list(np.flatnonzero(status[1:] != status[:-1]) + 1)
    must = changes + ([len(status) - 1] if len(status) - 1 not in changes else [])
    if n <= len(must):
        return np.array(sorted(must[:n]))
    rest = np.setdiff1d(np.arange(len(status)), must)
    w = np.where(is_key[rest], 6.0, 1.0)
    extra = rng.choice(rest, size=min(n - len(must), len(rest)), replace=False, p=w / w.sum())
    return np.sort(np.concatenate([must, extra])).astype(int)


def _rotate_quats(rng, quats: np.ndarray, sigma: float) -> np.ndarray:
    noise = Rotation.from_rotvec(rng.normal(0.0, sigma, (len(quats), 3)))
    return (noise * Rotation.from_quat(quats)).as_quat()


def _sign_continuous(quats: np.ndarray) -> np.ndarray:
    """Unit quaternions, the first with w >= 0, each on the same side as the one before."""
    q = quats / np.linalg.norm(quats, axis=1, keepdims=True)
    if q[0, 3] < 0:
        q[0] = -q[0]
    for t in range(1, len(q)):
        if q[t] @ q[t - 1] < 0:
            q[t] = -q[t]
    return q


SLOPPY_KINDS = ("noisy", "detour", "no_retreat")


def make_demonstration(
    rng: np.random.Generator,
    family: str,
    anchors: dict,
    task: dict,
    style: _UserStyle,
    n_waypoints: int,
    max_waypoints: int,
    sloppy: str | None = None,
    pose: Rotation | None = None,
) -> np.ndarray:
    """One raw demonstration (n, 10): keyframes of the family, densified, sampled, noised.

    ``sloppy`` is None or one of SLOPPY_KINDS: large noise, a wrong detour through a point
    5-15 cm off the path, or a demonstration that stops before the final retreat. ``pose``
    turns the whole demonstration with its part (``part_pose_spread``): keyframes are made in
    the part's own frame, facing the robot.
    """
    keys = _KEYFRAMES[family](rng, style, anchors, task)
    if sloppy == "no_retreat":
        keys = [k for k in keys if not k.retreat]
    pos, quat, status, is_key = _densify(keys, max(40, 2 * max_waypoints))
    idx = _pick_waypoints(rng, status, is_key, n_waypoints)
    pos, quat, status = pos[idx], quat[idx], status[idx]
    noise_pos, noise_rot = style.noise_pos, style.noise_rot
    if sloppy == "noisy":
        noise_pos, noise_rot = rng.uniform(0.015, 0.03), np.deg2rad(rng.uniform(8, 15))
    pos = pos + rng.normal(0.0, noise_pos, pos.shape)
    quat = _rotate_quats(rng, quat, noise_rot)
    if sloppy == "detour" and len(pos) >= 3:
        # A wrong waypoint replaces one in the middle that is not a gripper change.
        inner = [i for i in range(1, len(pos) - 1) if status[i] == status[i - 1]]
        i = int(rng.choice(inner)) if inner else int(rng.integers(1, len(pos)))
        direction = rng.normal(size=3)
        detour = 0.5 * (pos[i - 1] + pos[i]) + direction / np.linalg.norm(direction) * rng.uniform(0.05, 0.15)
        pos = np.insert(pos, i, detour, axis=0)
        quat = np.insert(quat, i, quat[i - 1], axis=0)
        status = np.insert(status, i, status[i - 1])
        if len(pos) > max_waypoints:  # drop a plain waypoint to stay within the limit
            plain = [j for j in range(1, len(pos) - 1) if j != i and status[j] == status[j - 1]]
            if plain:
                j = int(rng.choice(plain))
                pos, quat, status = np.delete(pos, j, 0), np.delete(quat, j, 0), np.delete(status, j)
            else:
                pos, quat, status = np.delete(pos, i, 0), np.delete(quat, i, 0), np.delete(status, i)
    if pose is not None:
        pos, quat = pose.apply(pos), (pose * Rotation.from_quat(quat)).as_quat()
    pos = np.clip(pos, -POSITION_LIMIT, POSITION_LIMIT)
    grip = np.stack([gripper_one_hot(s) for s in status])
    return np.concatenate([grip, pos, _sign_continuous(quat)], axis=1)


# ----------------------------------------------------------------------------------------
# The dataset


def _check_int(name: str, value, minimum: int) -> int:
    if isinstance(value, bool):
        raise ValueError(f"{name} must be an integer, got {value!r}")
    try:
        value = operator.index(value)
    except TypeError:
        raise ValueError(f"{name} must be an integer, got {value!r}") from None
    if value < minimum:
        raise ValueError(f"{name} must be >= {minimum}, got {value}")
    return value


def _check_float(name: str, value, low: float, high: float) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not low <= value <= high:
        raise ValueError(f"{name} must be a number in [{low:g}, {high:g}], got {value!r}")
    return float(value)


def object_ids(n_objects: int) -> list[str]:
    """"obj001", "obj002", ..., skipping the numbers the real dataset lacks (obj028, ...)."""
    ids, number = [], 0
    while len(ids) < n_objects:
        number += 1
        if number not in SKIPPED_OBJECT_NUMBERS:
            ids.append(f"obj{number:03d}")
    return ids


def _family_quota(n_parts: int) -> dict:
    """Parts per family at FAMILY_SHARES (largest remainder), every family once where possible."""
    shares = np.array([FAMILY_SHARES[f] for f in FAMILIES])
    counts = np.floor(shares * n_parts).astype(int)
    if n_parts >= len(FAMILIES):
        counts = np.maximum(counts, 1)
    while counts.sum() > n_parts:
        counts[np.argmax(counts)] -= 1
    remainder = shares * n_parts - counts
    for i in np.argsort(-remainder)[: n_parts - counts.sum()]:
        counts[i] += 1
    return dict(zip(FAMILIES, counts.tolist()))


def _plan_objects(rng, n_objects: int, n_parts: int) -> list[tuple[ObjectKind, list[str]]]:
    """Each object's kind and its parts' families, close to the family quota."""
    quota = _family_quota(n_parts)
    parts_per_object = 1 + rng.multinomial(n_parts - n_objects, np.full(n_objects, 1.0 / n_objects))
    # Each object's first part takes a family still owed (every family once before any twice,
    # so that small datasets get all of them); the object's kind must offer it; extra parts
    # follow the kind's weights, nudged towards the families still owed.
    owed = dict(quota)
    uses = np.zeros(len(KINDS))
    plans = []
    for n in parts_per_object:
        # Priority: a family not seen yet, then the biggest debt, then chance.
        unseen = [owed[f] == quota[f] for f in FAMILIES]
        priority = [(u and owed[f] > 0, owed[f], rng.random()) for f, u in zip(FAMILIES, unseen)]
        best = max(range(len(FAMILIES)), key=priority.__getitem__)
        first = FAMILIES[best] if owed[FAMILIES[best]] > 0 else None
        # An object with several parts is of a kind with several families (no 4-trigger glue gun).
        kinds = [i for i, k in enumerate(KINDS)
                 if (first is None or first in k.families) and (n == 1 or len(k.families) > 1)]
        # Kinds used less so far are likelier: a dataset covers many kinds of objects.
        w = 1.0 / (1.0 + uses[kinds])
        kind_index = kinds[int(rng.choice(len(kinds), p=w / w.sum()))]
        uses[kind_index] += 1
        kind = KINDS[kind_index]
        fams = [first] if first else []
        while len(fams) < n:
            names = list(kind.families)
            w = np.array([kind.families[f] * (1.0 + max(owed[f] - fams.count(f), 0)) for f in names], float)
            fams.append(names[int(rng.choice(len(names), p=w / w.sum()))])
        for f in fams:
            owed[f] -= 1
        plans.append((kind, fams))
    return plans


def _instruction(rng, kind: ObjectKind, family: str, slots: dict, second: bool, vague: bool = False) -> str:
    """One manual step; ``vague`` takes wording shared by every family (_VAGUE_TEMPLATES)."""
    templates = _VAGUE_TEMPLATES if vague else _SECOND_STEP_TEMPLATES[family] if second else TEMPLATES[family]
    if vague and family == "hold_below":  # a cup is held under an outlet, not "worked"
        templates = [t for t in templates if "{part_word}" not in t]
    if not slots.get("position"):  # no position word for a part that is alone of its family
        templates = [t for t in templates if "{position}" not in t] or templates
    purposes = kind.purposes.get(family, _GENERIC_PURPOSES[family])
    filled = dict(slots)
    filled["purpose"] = purposes[int(rng.integers(len(purposes)))].format(thing=slots["thing"])
    filled["position"] = slots.get("position") or "front"
    filled["part_word"] = _PART_WORDS[int(rng.integers(len(_PART_WORDS)))]
    return templates[int(rng.integers(len(templates)))].format(**filled)


def _position_words(rng, n: int) -> tuple:
    if n == 1:
        return ("",)
    if n in _POSITIONS_BY_COUNT:
        options = _POSITIONS_BY_COUNT[n]
        return options[int(rng.integers(len(options)))]
    return _ORDINALS[:n] if n <= len(_ORDINALS) else tuple(f"number {i + 1}" for i in range(n))


def _validate(n_objects, n_parts, n_instructions, n_demos, n_users, min_waypoints, max_waypoints,
              sloppy_fraction, points_per_part):
    n_objects = _check_int("n_objects", n_objects, 1)
    n_parts = _check_int("n_parts", n_parts, 1)
    if n_parts < n_objects:
        raise ValueError(f"n_parts must be >= n_objects (every object has a part), got {n_parts} < {n_objects}")
    n_instructions = _check_int("n_instructions", n_instructions, 1)
    if not n_parts <= n_instructions <= 2 * n_parts:
        raise ValueError(
            f"n_instructions must be between n_parts and 2 * n_parts (a part has one or two manual steps), "
            f"got {n_instructions} for {n_parts} parts"
        )
    n_demos = _check_int("n_demos", n_demos, 1)
    n_users = _check_int("n_users", n_users, 1)
    if n_users > n_demos:
        raise ValueError(f"n_users must be <= n_demos (every user gives a demonstration), got {n_users} > {n_demos}")
    min_waypoints = _check_int("min_waypoints", min_waypoints, 3)  # grasp-move-release needs 3
    max_waypoints = _check_int("max_waypoints", max_waypoints, 3)
    if max_waypoints < min_waypoints:
        raise ValueError(f"max_waypoints must be >= min_waypoints, got {max_waypoints} < {min_waypoints}")
    if isinstance(sloppy_fraction, bool) or not isinstance(sloppy_fraction, (int, float)) \
            or not 0.0 <= sloppy_fraction <= 1.0:
        raise ValueError(f"sloppy_fraction must be a number in [0, 1], got {sloppy_fraction!r}")
    points_per_part = _check_int("points_per_part", points_per_part, 10)
    return (n_objects, n_parts, n_instructions, n_demos, n_users, min_waypoints, max_waypoints,
            float(sloppy_fraction), points_per_part)


def _demos_per_pair(rng, n_pairs: int, n_demos: int) -> np.ndarray:
    """Demonstrations per pair: as even a floor as fits (at most 2), the rest to popular pairs."""
    base = min(2, n_demos // n_pairs)
    counts = np.full(n_pairs, base)
    if base == 0:
        counts[rng.choice(n_pairs, n_demos, replace=False)] = 1
        return counts
    popularity = rng.gamma(5.0, 1.0, n_pairs)
    return counts + rng.multinomial(n_demos - base * n_pairs, popularity / popularity.sum())


def _assign_users(rng, n_demos: int, n_users: int) -> np.ndarray:
    """User index per demonstration: everyone at least once, a few eager users do many."""
    activity = rng.pareto(1.5, n_users) + 0.2
    users = np.concatenate([np.arange(n_users), rng.choice(n_users, n_demos - n_users, p=activity / activity.sum())])
    return rng.permutation(users)


def _unique_hex(rng, taken: set) -> str:
    while True:
        h = rng.bytes(16).hex()
        if h not in taken:
            taken.add(h)
            return h


def generate_synthetic(
    *,
    n_objects: int = 116,
    n_parts: int = 249,
    n_instructions: int = 250,
    n_demos: int = 1225,
    n_users: int = 71,
    min_waypoints: int = 3,
    max_waypoints: int = 20,
    sloppy_fraction: float = 0.1,
    points_per_part: int = 400,
    family_overlap: float = DIFFICULTY["family_overlap"],
    user_style: float = DIFFICULTY["user_style"],
    instruction_ambiguity: float = DIFFICULTY["instruction_ambiguity"],
    part_pose_spread: float = DIFFICULTY["part_pose_spread"],
    seed: int = 0,
) -> RawDataset:
    """A Robobarista-like dataset (thesis Section 5-1) from ``seed``, with folds 1..5.

    Rules: ``n_objects <= n_parts <= n_instructions <= 2 * n_parts`` (a pair is one manual
    step of a part; ``n_instructions - n_parts`` parts get a second step), ``n_users <=
    n_demos``, ``3 <= min_waypoints <= max_waypoints``, ``0 <= sloppy_fraction <= 1``.
    Every pair gets a demonstration when ``n_demos >= n_instructions`` (two when there are
    twice as many), the rest go to randomly popular pairs. Raises ValueError naming the
    argument on bad input.

    Difficulty (all 0 gives six cleanly separated families, every user alike):

    - ``family_overlap`` in [0, 1]: the share of parts shaped like a look-alike family's
      (LOOKALIKE), and half that share of levers are pushed down with a closed gripper like
      a button (gripper pattern ("close",) instead of open-close-open);
    - ``user_style`` in [0, 3]: how far each user's persistent habits (offsets, start,
      approach height, gripper orientation, speed, when they close the gripper, how far they
      back off) stray from the typical user's; 1 is a crowd like the real one's;
    - ``instruction_ambiguity`` in [0, 1]: the share of manual steps in vague wording that
      fits several families (_VAGUE_TEMPLATES);
    - ``part_pose_spread`` in [0, 180] degrees: each part (cloud and demonstrations) turns by
      up to this much about the vertical, so parts no longer all face the robot.

    Each knob draws the same random numbers whatever its value, so with one seed the same
    objects, pairs and users come out and only what the knob controls changes.
    """
    (n_objects, n_parts, n_instructions, n_demos, n_users, min_waypoints, max_waypoints,
     sloppy_fraction, points_per_part) = _validate(
        n_objects, n_parts, n_instructions, n_demos, n_users, min_waypoints, max_waypoints,
        sloppy_fraction, points_per_part)
    family_overlap = _check_float("family_overlap", family_overlap, 0.0, 1.0)
    user_style = _check_float("user_style", user_style, 0.0, 3.0)
    instruction_ambiguity = _check_float("instruction_ambiguity", instruction_ambiguity, 0.0, 1.0)
    part_pose_spread = _check_float("part_pose_spread", part_pose_spread, 0.0, 180.0)
    rng = np.random.default_rng(seed)

    def child() -> np.random.Generator:
        """A generator of its own for one part, step or demonstration: what it draws (which
        depends on the knobs) leaves the main sequence, and so everything else, unchanged."""
        return np.random.default_rng(int(rng.integers(2**63)))

    # Objects, parts and their point-clouds.
    clouds, part_info = [], []  # part_info: (object_id, part_id, family, anchors, kind, slots, extra)
    for object_id, (kind, families) in zip(object_ids(n_objects), _plan_objects(rng, n_objects, n_parts)):
        thing = kind.things[int(rng.integers(len(kind.things)))]
        # dict.fromkeys, not set: a set's order changes between processes and so would the draws.
        positions = {f: list(_position_words(rng, families.count(f))) for f in dict.fromkeys(families)}
        for j, family in enumerate(families):
            colour = list(COLOURS)[int(rng.integers(len(COLOURS)))]
            part_rng = child()
            # Half as many push-down levers as look-alike parts: the gripper mix stays near the real one.
            lookalike, push, turn = rng.random() < family_overlap, rng.random() < family_overlap / 2, rng.uniform(-1, 1)
            shape = LOOKALIKE.get(family) if lookalike else None
            points, anchors = make_part_cloud(part_rng, family, points_per_part, colour, shape=shape)
            pose = Rotation.from_euler("z", turn * part_pose_spread, degrees=True) if part_pose_spread else None
            if pose is not None:
                points[:, :3] = pose.apply(points[:, :3])
            part_id = f"part{j + 1}"
            clouds.append(PartCloud(object_id, part_id, points))
            # Each outlet, button or lever may serve its own drink; the first part names the object's.
            part_thing = thing if j == 0 else kind.things[int(rng.integers(len(kind.things)))]
            slots = {"thing": part_thing, "colour": colour, "position": positions[family].pop(0),
                     "object": kind.noun, "vessel": _VESSELS[int(rng.integers(len(_VESSELS)))],
                     "outlet": _OUTLETS[int(rng.integers(len(_OUTLETS)))],
                     "count": _COUNTS[int(rng.integers(len(_COUNTS)))]}
            extra = {"pose": pose, "push": bool(push and family == "pull_lever")}
            part_info.append((object_id, part_id, family, anchors, kind, slots, extra))

    # Manual steps (pairs): one per part, a second one for some parts.
    second = set(rng.choice(n_parts, n_instructions - n_parts, replace=False).tolist())
    pairs, tasks, pair_anchors, pair_pose = [], [], [], []
    step_of_object: dict[str, int] = {}
    for i, (object_id, part_id, family, anchors, kind, slots, extra) in enumerate(part_info):
        direction = 1.0 if rng.random() < 0.5 else -1.0
        for repeat in range(2 if i in second else 1):
            if repeat:
                direction = -direction  # the second step of a knob turns it back
            step_slots = dict(slots, direction="clockwise" if direction > 0 else "counterclockwise")
            step_rng, vague = child(), rng.random() < instruction_ambiguity
            instruction = _instruction(step_rng, kind, family, step_slots, second=bool(repeat), vague=vague)
            step = step_of_object.get(object_id, 0)
            step_of_object[object_id] = step + 1
            pairs.append(Pair(object_id, part_id, step, instruction, family))
            squeezes = 3 if "three times" in instruction else 2 if "twice" in instruction else 1
            tasks.append({"direction": direction, "squeezes": squeezes, "push": extra["push"]})
            pair_anchors.append(anchors)
            pair_pose.append(extra["pose"])

    ids = sorted({c.object_id for c in clouds})
    fold_order = rng.permutation(len(ids))
    folds = {ids[j]: int(i % N_FOLDS) + 1 for i, j in enumerate(fold_order)}

    # Users and demonstrations.
    styles = [_make_user(rng, user_style) for _ in range(n_users)]
    user_names = [f"user{u + 1:02d}" for u in range(n_users)]
    per_pair = _demos_per_pair(rng, len(pairs), n_demos)
    pair_of_demo = np.repeat(np.arange(len(pairs)), per_pair)
    user_of_demo = _assign_users(rng, n_demos, n_users)
    sloppy = np.full(n_demos, None, dtype=object)
    sloppy_idx = rng.choice(n_demos, int(round(sloppy_fraction * n_demos)), replace=False)
    sloppy[sloppy_idx] = [SLOPPY_KINDS[k] for k in rng.integers(len(SLOPPY_KINDS), size=len(sloppy_idx))]
    demos, taken = [], set()
    for d in range(n_demos):
        k = pair_of_demo[d]
        pair, style, demo_rng = pairs[k], styles[user_of_demo[d]], child()
        kind_of_sloppy = sloppy[d]
        if kind_of_sloppy == "no_retreat" and pair.family == "hold_below":
            kind_of_sloppy = "noisy"  # a hold has no retreat to miss
        n_wp = int(np.clip(round(demo_rng.normal(style.mean_waypoints, 1.5)), min_waypoints, max_waypoints))
        waypoints = make_demonstration(demo_rng, pair.family, pair_anchors[k], tasks[k], style, n_wp, max_waypoints,
                                       kind_of_sloppy, pose=pair_pose[k])
        demos.append(Demonstration(
            uuid=_unique_hex(rng, taken), object_id=pair.object_id, part_id=pair.part_id, step=pair.step,
            waypoints=waypoints, user=user_names[user_of_demo[d]], family=pair.family,
        ))
    return RawDataset(clouds=clouds, pairs=pairs, demos=demos, folds=folds)
