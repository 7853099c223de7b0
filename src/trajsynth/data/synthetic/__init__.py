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

Modules: ``families`` (names, gripper patterns, shares), ``vocabulary`` (the words, from
``vocabulary.yaml``), ``geometry`` (part point-clouds), ``users`` (habits), ``keyframes`` (the
motion of each family), ``demonstration`` (keyframes to raw waypoints), ``instructions``
(manual-step wording) and ``assemble`` (the dataset, ``generate_synthetic``).
"""

from .assemble import generate_synthetic
from .demonstration import POSITION_LIMIT
from .families import FAMILIES, GRIPPER_PATTERNS

__all__ = ["FAMILIES", "GRIPPER_PATTERNS", "POSITION_LIMIT", "generate_synthetic"]
