# A second robot: a pair of fast industrial arms with short-stroke grippers on a wide wrist, mounted
# above and beside the cube so that each arm reaches all six headings. Shows that the profile, not the code,
# carries the robot: `rubikbot plan SCRAMBLE --robot examples/fast_arms.yaml`.
name: fast-arms
description: >-
  Two fast 7-axis arms with parallel grippers; wide wrist range; both arms reach every heading.

arms:
  left:
    headings: ["+x", "-x", "+y", "-y", "+z", "-z"]
  right:
    headings: ["+x", "-x", "+y", "-y", "+z", "-z"]

rules:
  sole_hold_depths: [2]
  turner: {depth: 1, span: C}
  turn_angles: [90, -90, 180, -180]
  reorient_angles: [90, -90, 180, -180]
  reorient_spans: [C]

start:
  orientation: UF
  left: "-y/r0/d2/C"
  right: away

durations:
  transit_s: 0.6
  reposition_s: 0.45
  approach_s: 0.25
  retreat_s: 0.2
  close_s: 0.15
  open_s: 0.12
  roll_90_s: 0.3
  roll_180_s: 0.5
  pretouch_s: 0.2

fsm:
  left:
    faces: FBR
    grasps: ["-y/r0/d2/LC", "-y/r0/d2/C", "-y/r0/d2/CR"]
  right:
    faces: UDL
    grasps: ["+y/r1/d2/LC", "+y/r1/d2/C", "+y/r1/d2/CR"]

# Error model (rubikbot.sensing.errors; see docs/sensing.md): the PR2's sensors and cube, stiffer and
# more repeatable arms (smaller transit error and drift).
# Millimetres and degrees. Sigmas are standard deviations of zero-mean Gaussians.
error_model:
  cubie_mm: 19.0               # a standard 57 mm cube
  pad_mm: 12.0                 # contact patch of a fingertip pad along the approach direction
  initial:                     # belief error after pick-up and camera inspection, per axis
    position_mm: 1.0
    rotation_deg: 1.0
  actuation:
    transit_mm: 0.7            # end-effector error after a transit to a pre-grasp pose, per axis
    approach_mm: 0.3           # added by the short straight approach from pre-grasp to contact
    roll_deg: 1.0              # wrist roll error of a turn or reorientation
  # Every disturbance of the holder (a turn, a handoff, a regrasp, a reorientation) is a step of a
  # random walk of the cube's true pose away from the believed one. Sigmas per axis of the holder's
  # frame [h, p, t].
  slip:                        # the cube slides / pivots in the holder's pads (changes the grip)
    turn:     {position_mm: [0.15, 0.02, 0.08], rotation_deg: [0.1, 0.3, 0.1]}
    handoff:  {position_mm: [0.2, 0.02, 0.1], rotation_deg: [0.1, 0.4, 0.1]}
    regrasp:  {position_mm: [0.2, 0.02, 0.1], rotation_deg: [0.1, 0.4, 0.1]}
    reorient: {position_mm: [0.15, 0.02, 0.08], rotation_deg: [0.1, 0.3, 0.1]}
  drift:                       # the holder's arm gives a little under load
    turn:     {position_mm: 0.2, rotation_deg: 0.2}
    handoff:  {position_mm: 0.2, rotation_deg: 0.2}
    regrasp:  {position_mm: 0.2, rotation_deg: 0.2}
    reorient: {position_mm: 0.2, rotation_deg: 0.2}
  tolerance:
    layer_mm: 3.5              # (cubie - pad) / 2: a depth-1 pad beyond this grips two layers or the rim
    hold_mm: 7.0               # a depth-2 holding pad this much too shallow loses the cube
    turn_deg: 8.0              # corner cutting: a crossing layer misaligned more than this jams a turn
  sensor:                      # fingertip optical time-of-flight pre-touch sensors
    range_mm: [2.0, 60.0]
    noise_mm: 1.0

# Pre-touch scan geometry (rubikbot.sensing.pretouch). Gripper frame (h, p, t) at the grasp pose, mm;
# beams of the finger at +p (the finger at -p carries the mirror image). Fingers open to 80 mm.
pretouch:
  beams:
    - {origin: [4.0, 40.0, 6.0], direction: [0.0, -1.0, 0.0]}      # inward, at the fingertip
    - {origin: [4.0, 40.0, -6.0], direction: [0.0, -1.0, 0.0]}
    - {origin: [8.0, 40.0, 6.0], direction: [0.574, -0.819, 0.0]}  # forward, 55 deg inward
    - {origin: [8.0, 40.0, -6.0], direction: [0.574, -0.819, 0.0]}
  scan_mm: [-48.0, -4.0]       # the gripper pauses at `samples` points of its approach
  samples: 8
  capture_mm: 15.0             # an estimate beyond this is not trusted
  min_returns: 6
  edge_margin_mm: 2.0
