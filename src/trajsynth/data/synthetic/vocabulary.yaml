# The words of the synthetic generator: colours, object kinds, and the manual-step wording of
# each task family (trajsynth.data.synthetic.vocabulary loads and checks this file).
#
# Order matters: the generator draws entries by their index, so reordering, adding or removing
# an entry changes the dataset that a seed gives (and every number computed from it).
# Slots in braces are filled per part and step: {thing}, {colour}, {position}, {object},
# {vessel}, {outlet}, {count}, {direction}, {purpose} and, in vague steps, {part_word}.

colours:  # name -> RGB of a part's points (before the per-point colour noise)
  red: [200, 30, 35]
  blue: [30, 70, 190]
  green: [40, 160, 60]
  white: [235, 235, 230]
  black: [25, 25, 28]
  silver: [180, 182, 188]
  yellow: [230, 200, 40]
  orange: [240, 130, 30]
  grey: [120, 120, 125]
  brown: [110, 70, 40]
  purple: [120, 50, 150]
  pink: [230, 120, 170]

# What an object is called, the weight of each family among its parts, what it dispenses or works
# on ({thing}), and per family the purposes of its manual steps ({purpose}; a family without
# purposes here takes generic_purposes).
object_kinds:
  - noun: "coffee machine"
    families: {hold_below: 3, press_button: 3, rotate_knob: 1}
    things: ["coffee", "espresso", "decaf", "cappuccino", "latte", "mocha", "hot water", "milk", "cream"]
    purposes:
      press_button: ["brew {thing}", "start brewing", "make a {thing}", "turn on the machine"]
      rotate_knob: ["choose the strength", "select a bigger cup", "froth the milk"]
  - noun: "espresso maker"
    families: {hold_below: 2, press_button: 2, pull_lever: 1}
    things: ["espresso", "coffee", "steamed milk"]
    purposes:
      press_button: ["brew {thing}", "start the pump"]
      pull_lever: ["lock the filter", "release the steam"]
  - noun: "juice dispenser"
    families: {hold_below: 3, pull_lever: 2, press_button: 1}
    things:
      - "orange juice"
      - "apple juice"
      - "white grape juice"
      - "passion orange guava juice"
      - "cranberry juice"
      - "pineapple juice"
      - "lemonade"
      - "fruit punch"
    purposes:
      press_button: &drink_purposes ["dispense {thing}", "pour {thing}", "fill the cup with {thing}", "get {thing}"]
      pull_lever: *drink_purposes
  - noun: "soda fountain"
    families: {hold_below: 3, press_button: 2, pull_lever: 1}
    things: ["cola", "root beer", "ginger ale", "iced tea", "sparkling water", "diet cola", "orange soda"]
    purposes:
      press_button: *drink_purposes
      pull_lever: *drink_purposes
  - noun: "water cooler"
    families: {pull_lever: 2, press_button: 1, hold_below: 2}
    things: ["cold water", "hot water"]
    purposes:
      press_button: *drink_purposes
      pull_lever: *drink_purposes
  - noun: "tea urn"
    families: {pull_lever: 2, hold_below: 2, rotate_knob: 1}
    things: ["tea", "hot water", "green tea", "chai", "hot chocolate"]
    purposes:
      pull_lever: *drink_purposes
      rotate_knob: ["open the tap", "set the temperature"]
  - noun: "cereal dispenser"
    families: {rotate_knob: 3, hold_below: 2}
    things: ["cereal", "granola", "cornflakes", "nuts", "candy"]
    purposes:
      rotate_knob: ["dispense {thing}", "fill the bowl with {thing}"]
  - noun: "stapler"
    families: {pull_lever: 1}
    things: ["paper"]
    purposes:
      pull_lever: ["staple the paper", "staple the papers together"]
  - noun: "hole punch"
    families: {pull_lever: 1}
    things: ["paper"]
    purposes:
      pull_lever: ["punch holes", "punch holes in the paper"]
  - noun: "paper cutter"
    families: {pull_lever: 1}
    things: ["paper"]
    purposes:
      pull_lever: ["cut the paper", "trim the sheet"]
  - noun: "toilet"
    families: {pull_lever: 2, press_button: 1}
    things: ["water"]
    purposes:
      pull_lever: ["flush"]
      press_button: ["flush", "flush the toilet"]
  - noun: "faucet"
    families: {rotate_knob: 2, pull_lever: 1, hold_below: 1}
    things: ["water", "hot water", "cold water"]
    purposes:
      rotate_knob: ["start the water", "stop the water", "get hot water", "adjust the temperature"]
      pull_lever: ["start the water", "get {thing}"]
  - noun: "stove"
    families: {rotate_knob: 3, press_button: 1}
    things: ["burner", "gas"]
    purposes:
      rotate_knob: ["light the burner", "turn off the gas", "lower the heat"]
      press_button: ["ignite the burner", "start the timer"]
  - noun: "toaster"
    families: {pull_lever: 2, rotate_knob: 1, press_button: 1}
    things: ["bread", "toast", "bagel"]
    purposes:
      pull_lever: ["toast the bread", "lower the bagel"]
      rotate_knob: ["set the darkness", "choose the toasting time"]
      press_button: ["cancel toasting", "pop the toast"]
  - noun: "microwave"
    families: {pull_door: 2, press_button: 2, rotate_knob: 1}
    things: ["food", "popcorn"]
    purposes:
      pull_door: ["put the food inside", "take out the popcorn"]
      press_button: ["open the door", "start heating", "heat the {thing}", "stop the timer"]
      rotate_knob: ["set the timer", "set the power level"]
  - noun: "refrigerator"
    families: {pull_door: 3, hold_below: 1, press_button: 1}
    things: ["ice", "cold water", "crushed ice"]
    purposes:
      pull_door: ["get the milk", "take out a drink"]
      press_button: ["get {thing}", "switch the light on"]
  - noun: "cabinet"
    families: {pull_door: 3}
    things: ["dishes"]
    purposes:
      pull_door: ["get a plate", "put away the dishes"]
  - noun: "oven"
    families: {pull_door: 2, rotate_knob: 2}
    things: ["pizza", "food"]
    purposes:
      pull_door: ["check the pizza", "take out the food"]
      rotate_knob: ["set the temperature", "preheat the oven", "turn off the oven"]
  - noun: "dishwasher"
    families: {pull_door: 2, press_button: 1}
    things: ["dishes"]
    purposes:
      pull_door: ["load the dishes"]
      press_button: ["start the wash", "start the program"]
  - noun: "spray bottle"
    families: {squeeze_trigger: 1}
    things: ["cleaner", "water", "window cleaner"]
    purposes:
      squeeze_trigger: ["spray the {thing}", "spray {thing} onto the paper towel", "mist the plants"]
  - noun: "water gun"
    families: {squeeze_trigger: 2, press_button: 1}
    things: ["water"]
    purposes:
      squeeze_trigger: ["shoot water", "squirt water at the target"]
      press_button: ["pump the tank"]
  - noun: "glue gun"
    families: {squeeze_trigger: 1}
    things: ["glue"]
    purposes:
      squeeze_trigger: ["apply glue", "push out the glue stick"]
  - noun: "drill"
    families: {squeeze_trigger: 2, press_button: 1}
    things: ["screw"]
    purposes:
      squeeze_trigger: ["start the drill", "drive the screw"]
      press_button: ["reverse the direction", "release the battery"]
  - noun: "remote control"
    families: {squeeze_trigger: 2, press_button: 2}
    things: ["toy car"]
    purposes:
      squeeze_trigger: ["make the car go forward", "drive the toy car"]
      press_button: ["turn on the toy car", "honk the horn"]
  - noun: "lamp"
    families: {rotate_knob: 1, press_button: 2}
    things: ["light"]
    purposes:
      rotate_knob: ["dim the light", "turn on the light"]
      press_button: ["turn on the light", "switch off the lamp"]
  - noun: "radio"
    families: {rotate_knob: 2, press_button: 1}
    things: ["music", "station"]
    purposes:
      rotate_knob: ["turn up the volume", "find a station", "change the channel"]
      press_button: ["turn on the power", "play the music"]
  - noun: "fan"
    families: {rotate_knob: 1, press_button: 2}
    things: ["air"]
    purposes:
      rotate_knob: ["change the speed"]
      press_button: ["start the fan", "make it oscillate"]
  - noun: "washing machine"
    families: {rotate_knob: 2, press_button: 1, pull_door: 1}
    things: ["laundry", "clothes"]
    purposes:
      rotate_knob: ["select the program", "the desired setting"]
      press_button: ["start the wash", "pause the machine"]
      pull_door: ["take out the laundry", "load the clothes"]
  - noun: "elevator panel"
    families: {press_button: 1}
    things: ["floor"]
    purposes:
      press_button: ["call the elevator", "go to the lobby", "open the door", "close the door"]
  - noun: "vending machine"
    families: {press_button: 2, pull_door: 1}
    things: ["snack", "chips", "soda"]
    purposes:
      press_button: ["buy a {thing}", "get your change"]
      pull_door: ["take out the {thing}"]
  - noun: "blender"
    families: {press_button: 2, rotate_knob: 1}
    things: ["smoothie", "ice"]
    purposes:
      press_button: ["blend the {thing}", "crush the ice", "pulse"]
      rotate_knob: ["increase the speed", "set the speed"]
  - noun: "safe"
    families: {rotate_knob: 2, pull_door: 1}
    things: ["lock"]
    purposes:
      rotate_knob: ["unlock the safe", "enter the combination"]
      pull_door: ["open the safe"]
  - noun: "beer tap"
    families: {pull_lever: 2, hold_below: 2}
    things: ["beer", "lager", "ale", "cider"]
    purposes:
      pull_lever: ["pour the {thing}", "pour a pint of {thing}"]
  - noun: "kettle"
    families: {press_button: 1, pull_lever: 1}
    things: ["water"]
    purposes:
      press_button: ["boil the {thing}", "open the lid"]
      pull_lever: ["switch the kettle on"]
  - noun: "soap dispenser"
    families: {press_button: 2, hold_below: 1}
    things: ["soap", "lotion", "sanitizer"]
    purposes:
      press_button: ["get some {thing}", "pump out the {thing}"]
  - noun: "gumball machine"
    families: {rotate_knob: 2, pull_door: 1}
    things: ["gumball", "candy"]
    purposes:
      rotate_knob: ["get a {thing}", "release a {thing}"]
      pull_door: ["take the {thing}"]
  - noun: "thermostat"
    families: {rotate_knob: 2, press_button: 1}
    things: ["heating"]
    purposes:
      rotate_knob: ["raise the temperature", "make the room warmer", "make the room cooler"]
      press_button: ["switch the heating off", "hold the setting"]
  - noun: "shower"
    families: {rotate_knob: 2, pull_lever: 1}
    things: ["water"]
    purposes:
      rotate_knob: ["start the shower", "make the water warmer"]
      pull_lever: ["switch to the showerhead"]
  - noun: "printer"
    families: {press_button: 2, pull_door: 1}
    things: ["document", "copy"]
    purposes:
      press_button: ["print the {thing}", "make a copy", "cancel the job"]
      pull_door: ["refill the paper tray", "clear the paper jam"]
  - noun: "car"
    families: {pull_door: 2, press_button: 1}
    things: ["trunk"]
    purposes:
      pull_door: ["get in the car", "open the trunk"]
      press_button: ["unlock the car", "sound the alarm"]
  - noun: "machine"  # an emergency stop on an industrial machine
    families: {press_button: 1}
    things: ["conveyor"]
    purposes:
      press_button: ["stop the machine", "stop the conveyor", "reset the machine"]

# A part's first manual step, per family.
templates:
  hold_below:
    - "Hold the cup below the nozzle."
    - "Hold the cup below the {thing} nozzle."
    - "Hold the cup below the {position} nozzle."
    - "Hold the cup below the spout."
    - "Hold the cup below the {position} spout."
    - "Hold the {vessel} below the {thing} spout."
    - "Hold the {vessel} under the {outlet} to get {thing}."
    - "Hold the {vessel} under the {position} {outlet} of the {object}."
    - "Hold a {vessel} below the {outlet} to fill it with {thing}."
    - "Position the {vessel} beneath the {outlet} and wait for the {thing}."
  press_button:
    - "Push the {colour} button."
    - "Push the {thing} button."
    - "Press the button to {purpose}."
    - "Press the {position} button to {purpose}."
    - "Push the {colour} button to {purpose}."
    - "Hit the button on the {object} to {purpose}."
    - "In an emergency, hit the push-button in the back."
    - "Gently press the {position} button on the {object}."
    - "Firmly push the button to {purpose}."
  pull_lever:
    - "Pull down the {position} lever to {purpose}."
    - "Push down on the {position} lever to {purpose}."
    - "Push down the lever to {purpose}."
    - "Press down on the handle to {purpose}."
    - "Press down on the {object}'s handle."
    - "Pull down the handle towards you to {purpose}."
    - "Pull the {colour} lever down to {purpose}."
    - "Pull the lever all the way down to {purpose}."
  rotate_knob:
    - "Rotate the knob {direction} to {purpose}."
    - "Turn the {colour} knob {direction} to {purpose}."
    - "Rotate the {position} knob {direction}."
    - "Turn the dial {direction} to {purpose}."
    - "Rotate the handle {direction} to {purpose}."
    - "Twist the knob {direction} until it stops."
    - "Grasp the knob and turn it {direction} to {purpose}."
  squeeze_trigger:
    - "Squeeze the trigger to {purpose}."
    - "Squeeze the {colour} trigger of the {object}."
    - "Pull the trigger to {purpose}."
    - "Squeeze the trigger {count} to {purpose}."
    - "Grab the {object} and squeeze the trigger."
    - "Hold the {object} firmly and squeeze the trigger to {purpose}."
  pull_door:
    - "Pull the door handle to open the {object}."
    - "Pull the handle to open the {object} door."
    - "Grab the {position} handle and pull the door open to {purpose}."
    - "Open the {object} door by pulling the handle."
    - "Pull open the door of the {object} to {purpose}."
    - "Turn the handle counterclockwise and pull to open the {object} door."
    - "Swing the {object} door open using the handle."

# A part's second manual step, after the first one.
second_step_templates:
  hold_below:
    - "Keep the cup below the nozzle until it is full."
  press_button:
    - "Press the button again to stop."
    - "Push the {colour} button once more to {purpose}."
  pull_lever:
    - "Push down the lever again to {purpose}."
  rotate_knob:
    - "Rotate the knob {direction} to turn it off."
    - "Turn the knob {direction} back."
  squeeze_trigger:
    - "Squeeze the trigger again to {purpose}."
  pull_door:
    - "Pull the handle again to open the door wider."

# Purposes of a family that the object kind does not list.
generic_purposes:
  hold_below: ["fill it", "get {thing}"]
  press_button: ["turn it on", "start it"]
  pull_lever: ["dispense"]
  rotate_knob: ["the desired setting", "turn on the power"]
  squeeze_trigger: ["spray"]
  pull_door: ["look inside"]

# Vague manual steps (instruction_ambiguity): wording that fits several families, as real
# manuals and crowd workers often write ("Use the handle to get water" may mean a lever, a knob
# or a door). Only the object noun, the purpose and a shared part word ({part_word}) remain as hints.
vague_templates:
  - "Use the {object} to {purpose}."
  - "Operate the {object} to {purpose}."
  - "Use the {part_word} to {purpose}."
  - "Use the {position} {part_word} on the {object}."
  - "Work the {part_word} of the {object}."
  - "Operate the {colour} {part_word}."
  - "Activate the {object}."
  - "Get {thing} from the {object}."
  - "Move the {part_word} to {purpose}."

part_words: ["handle", "control", "switch", "part"]
vessels: ["cup", "mug", "glass", "bowl", "pitcher", "bottle", "thermos", "carafe"]
outlets: ["nozzle", "spout", "tap", "spigot"]
counts: ["twice", "three times", "once"]
# Position words of the parts of one family on one object: by their count, one set drawn;
# more than three take ordinals, more than eight "number <i>".
positions_by_count:
  2: [["left", "right"], ["top", "bottom"], ["upper", "lower"]]
  3: [["left", "center", "right"], ["top", "middle", "bottom"]]
ordinals: ["first", "second", "third", "fourth", "fifth", "sixth", "seventh", "eighth"]
