"""The six task families the generator imitates (thesis Section 5-5-1, Figure 5-16) and how
often each occurs."""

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
